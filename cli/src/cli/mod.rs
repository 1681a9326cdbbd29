//! The `ashade` binary's parts: the arguments (`args`), the commands (`render`, `bench`,
//! `compare`, `conform`, `batch`) and the one progress reporter. Everything they compute is the library's; these
//! parse, call, print and pick exit codes.

/// `println!` that gives up quietly when stdout is closed (`ashade … | head`), as Unix
/// tools do, instead of panicking on the broken pipe.
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

/// `print!`, likewise.
macro_rules! say_part {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($t)*);
    }};
}

pub mod args;
pub mod batch;
pub mod bench;
pub mod compare;
pub mod conform;
pub mod progress;
pub mod render;
