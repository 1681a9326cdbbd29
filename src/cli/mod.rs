//! The `ashade` binary's parts: the arguments (`args`), the commands (`render`, `bench`,
//! `compare`) and the one progress reporter. Everything they compute is the library's; these
//! parse, call, print and pick exit codes.

pub mod args;
pub mod bench;
pub mod compare;
pub mod progress;
pub mod render;
