//! The `origami` binary: all of it lives in the `viewer` library.

fn main() {
    std::process::exit(viewer::main_with_args(std::env::args_os()));
}
