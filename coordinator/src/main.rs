//! `garmentfarm`: hands the command line to the library (`garmentfarm::main_from`).

fn main() {
    std::process::exit(garmentfarm::main_from(std::env::args_os()));
}
