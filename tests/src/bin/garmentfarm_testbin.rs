//! The real `garmentfarm` main plus the test executors for drape, scan and render (`farm_support`), so the
//! multi-process farm tests have a binary whose workers can run every stage. Only this test binary has them.

fn main() {
    gf_tests::farm_support::register_test_executors();
    std::process::exit(garmentfarm::main_from(std::env::args_os()));
}
