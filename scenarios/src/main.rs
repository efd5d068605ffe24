// mimalloc rather than the system allocator: a large skin's event queues and cell queues grow
// and shrink in many small buffers (a wheel slot gives its room back after every burst); with
// glibc's malloc a 10,000-cell run took 15-20 % longer than with mimalloc, and 5-15 % longer than
// before the slots gave their room back (docs/BENCHMARKS.md). tests/src/bin/hexskin-e2e.rs links
// the same allocator.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    std::process::exit(scenarios::cli::main());
}
