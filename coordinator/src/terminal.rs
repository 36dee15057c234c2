//! One live progress display and log lines on the same terminal: while a bar is shown, every log line is
//! printed above it (the bar is cleared, the line written, the bar drawn again), never through it.

use indicatif::ProgressBar;
use std::io::Write;
use std::sync::Mutex;
use tracing_subscriber::fmt::MakeWriter;

static ACTIVE: Mutex<Option<ProgressBar>> = Mutex::new(None);

/// Log lines go above `bar` until [`release`] (or until another bar is shown).
pub fn show(bar: &ProgressBar) {
    *ACTIVE.lock().unwrap_or_else(|e| e.into_inner()) = Some(bar.clone());
}

/// Log lines go straight to stderr again.
pub fn release() {
    *ACTIVE.lock().unwrap_or_else(|e| e.into_inner()) = None;
}

/// Print `line` above the bar being shown (or to stderr): for messages that are not log events.
pub fn print_above(line: &str) {
    let mut w = LogWriter::default();
    let _ = writeln!(w, "{line}");
}

/// One log event's text, written out when the event is complete.
#[derive(Debug, Default)]
pub struct LogWriter {
    buf: Vec<u8>,
}

impl Write for LogWriter {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.buf.extend_from_slice(b);
        Ok(b.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Drop for LogWriter {
    fn drop(&mut self) {
        if self.buf.is_empty() {
            return;
        }
        let bar = ACTIVE.lock().unwrap_or_else(|e| e.into_inner()).clone();
        let write = || {
            let _ = std::io::stderr().lock().write_all(&self.buf);
        };
        match bar {
            Some(b) if !b.is_hidden() => b.suspend(write),
            _ => write(),
        }
    }
}

/// The `tracing` writer of the binary.
#[derive(Debug)]
pub struct MakeLogWriter;

impl<'a> MakeWriter<'a> for MakeLogWriter {
    type Writer = LogWriter;

    fn make_writer(&'a self) -> LogWriter {
        LogWriter::default()
    }
}
