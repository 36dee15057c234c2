//! The farm's errors: the shared [`gf_dataset::Error`], split as the command line's exit codes are: bad input
//! (a config field, a database of another run, a missing executor) versus everything else. Messages name the
//! file and the field.

/// The farm's name for [`gf_dataset::Error`].
pub type FarmError = gf_dataset::Error;

impl From<crate::templates::TemplateError> for FarmError {
    fn from(e: crate::templates::TemplateError) -> Self {
        Self::Input(e.0)
    }
}
