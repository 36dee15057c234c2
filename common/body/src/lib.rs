//! Bodies: our own parametric default body (generated from measurements) and loading of any OBJ body.
