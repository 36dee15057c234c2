//! `garmentfarm`: hands the command line to the library (`garmentfarm::main_from`).

// mimalloc: the farm's dispatch path allocates per call (HTTP/2 frames, messages), where glibc malloc took an
// eighth of the coordinator's CPU.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    std::process::exit(garmentfarm::main_from(std::env::args_os()));
}
