//! The `hexskin` binary, linked in this package so its integration tests can run it (see the
//! crate doc), with the same allocator as `scenarios/src/main.rs`.

#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    std::process::exit(scenarios::cli::main());
}
