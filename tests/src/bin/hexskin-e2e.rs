//! The `hexskin` binary, linked in this package so its integration tests can run it (see the
//! crate doc).

fn main() {
    std::process::exit(scenarios::cli::main());
}
