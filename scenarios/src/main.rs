// mimalloc rather than the system allocator: a large skin's event queues and cell queues grow
// and shrink in many small buffers (a wheel slot gives its room back after every burst), and
// glibc's malloc made that churn cost ~15-20 % of a 10,000-cell run (docs/BENCHMARKS.md).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    std::process::exit(scenarios::cli::main());
}
