//! The one progress reporter of the binary.

/// The one progress reporter of the binary: a bar on a terminal, else a plain line every 10 s
/// (and at the first and last step); nothing at all when quiet. Shared by threads.
pub struct Progress {
    bar: std::sync::OnceLock<indicatif::ProgressBar>,
    tty: bool,
    quiet: bool,
    started: std::time::Instant,
    last_line: std::sync::Mutex<Option<std::time::Instant>>,
}

impl Progress {
    pub fn new(quiet: bool) -> Progress {
        use std::io::IsTerminal as _;
        Progress {
            bar: std::sync::OnceLock::new(),
            tty: std::io::stderr().is_terminal(),
            quiet,
            started: std::time::Instant::now(),
            last_line: std::sync::Mutex::new(None),
        }
    }

    /// Seconds since the reporter was made.
    pub fn seconds(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// `done` of `total` steps, the current one described by `what`.
    pub fn update(&self, done: usize, total: usize, what: &str) {
        if self.quiet {
            return;
        }
        if self.tty {
            let bar = self.bar.get_or_init(|| {
                let bar = indicatif::ProgressBar::new(total as u64);
                if let Ok(style) =
                    indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} eta {eta} {msg}")
                {
                    bar.set_style(style.progress_chars("=> "));
                }
                bar
            });
            bar.set_position(done as u64);
            bar.set_message(what.to_string());
        } else if let Ok(mut last) = self.last_line.lock() {
            if last.is_none_or(|t| t.elapsed().as_secs() >= 10) || done == total {
                eprintln!("[{:>5.0} s] {done}/{total} {what}", self.seconds());
                *last = Some(std::time::Instant::now());
            }
        }
    }

    /// Clears the bar, if one was drawn.
    pub fn finish(&self) {
        if let Some(bar) = self.bar.get() {
            bar.finish_and_clear();
        }
    }
}
