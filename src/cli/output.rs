//! The commands' standard output, every write checked: a closed pipe (`karman fly ... | head`)
//! or a full disk (`> /dev/full`) ends the command with a one-line error and exit code 2
//! instead of a panic. [`say!`](crate::say) and [`put!`](crate::put) are `println!` and `print!`
//! through [`line`] and [`write`]; after the first failed write nothing more is written, and
//! [`finish`] reports the failure.

use std::io::Write;
use std::sync::Mutex;

/// The first failed write of this process, if any.
static FAILURE: Mutex<Option<std::io::Error>> = Mutex::new(None);

/// Write `args` to standard output, unless an earlier write failed.
pub fn write(args: std::fmt::Arguments) {
    record(|out| out.write_fmt(args))
}

/// Run `write` on standard output unless an earlier write failed; keep its failure.
fn record(write: impl FnOnce(&mut std::io::StdoutLock) -> std::io::Result<()>) {
    let mut failure = FAILURE.lock().unwrap_or_else(|e| e.into_inner());
    if failure.is_none()
        && let Err(e) = write(&mut std::io::stdout().lock())
    {
        *failure = Some(e);
    }
}

/// Standard output as an [`std::io::Write`] for writers that stream (CSV sweeps): its
/// failures too are reported by [`finish`].
pub struct Stdout;

impl Write for Stdout {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        record(|out| out.write_all(buf));
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Write `args` and a newline to standard output, unless an earlier write failed.
pub fn line(args: std::fmt::Arguments) {
    write(format_args!("{args}\n"))
}

/// Whether a write to standard output has failed (a stream stops producing then).
pub fn failed() -> bool {
    FAILURE.lock().unwrap_or_else(|e| e.into_inner()).is_some()
}

/// Flush standard output; the first failed write or flush, if any.
pub fn finish() -> Result<(), std::io::Error> {
    let mut failure = FAILURE.lock().unwrap_or_else(|e| e.into_inner());
    match failure.take() {
        Some(e) => Err(e),
        None => std::io::stdout().flush(),
    }
}

/// `println!` for the commands, through [`line`]: a failed write is reported by [`finish`].
#[macro_export]
macro_rules! say {
    () => {
        $crate::cli::output::line(format_args!(""))
    };
    ($($arg:tt)*) => {
        $crate::cli::output::line(format_args!($($arg)*))
    };
}

/// `print!` for the commands, through [`write`]: a failed write is reported by [`finish`].
#[macro_export]
macro_rules! put {
    ($($arg:tt)*) => {
        $crate::cli::output::write(format_args!($($arg)*))
    };
}
