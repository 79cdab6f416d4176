//! The `gridtrace` binary: everything lives in the library; this only
//! chooses the allocator, hands over the arguments and exits with the code
//! the library chose.

/// Large blocks (the structures, the mesh, the rays) in 2 MiB pages: see
/// [`gridtrace::huge_pages`].
#[global_allocator]
static ALLOCATOR: gridtrace::huge_pages::HugePageAlloc = gridtrace::huge_pages::HugePageAlloc;

fn main() {
    // Rust starts programs with SIGPIPE ignored, so printing to a closed
    // pipe (`gridtrace bench ... | head -3`) makes `println!` panic. Restore
    // the default, which ends the process quietly as it does any Unix tool.
    #[cfg(unix)]
    // SAFETY: called before any other thread exists; SIG_DFL is a valid
    // disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    gridtrace::stop::install_signal_handlers();
    let args: Vec<String> = std::env::args().skip(1).collect();
    std::process::exit(gridtrace::cli::run(&args));
}
