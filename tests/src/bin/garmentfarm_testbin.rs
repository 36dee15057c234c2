//! The real `garmentfarm` main plus the test executors for drape, scan and render (`farm_support`), so the
//! multi-process farm tests have a binary whose workers can run every stage. Only this test binary has them.
//! With `GF_TESTBIN_STAGES=real` it registers none, and `main_from` registers the real drape, scan and render
//! executors: the process is then the `garmentfarm` binary (whose `main.rs` is the same one call), which a
//! test target of this crate cannot name with `CARGO_BIN_EXE_*`.

fn main() {
    if std::env::var_os("GF_TESTBIN_STAGES").is_none_or(|v| v != "real") {
        gf_tests::farm_support::register_test_executors();
    }
    std::process::exit(garmentfarm::main_from(std::env::args_os()));
}
