//! The `curio` binary: the command line of `curio_cli` (src/lib.rs) over the process's arguments.

fn main() -> std::process::ExitCode {
    curio_cli::main_with_args(std::env::args_os())
}
