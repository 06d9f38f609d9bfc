//! A dependency's panic contained where a file's bytes are handed to it.
//!
//! Decoders in dependencies (dicom-rs' pixel decoders among them) index out of bounds on
//! some damaged inputs. [`contained`] runs such a call under `catch_unwind` and turns a panic
//! into the file's [`IoError`], so that a damaged file is an error for its caller — one line
//! and exit code 2 in the CLI, an error answer in the viewer — and never ends the process.
//! The default panic message (and backtrace) is not printed for a contained panic: the first
//! call installs a panic hook that stays silent while the panicking thread is inside
//! [`contained`] and hands every other panic to the hook that was there before.

use std::cell::Cell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::Once;

use crate::IoError;

thread_local! {
    /// How many [`contained`] calls this thread is inside.
    static INSIDE: Cell<u32> = const { Cell::new(0) };
}

static HOOK: Once = Once::new();

/// Runs `f`, which reads `path` through a dependency; a panic inside becomes an
/// [`IoError::InvalidData`] about `what` with the panic's message.
pub fn contained<T>(
    path: &Path,
    what: &str,
    f: impl FnOnce() -> Result<T, IoError>,
) -> Result<T, IoError> {
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if INSIDE.with(|n| n.get()) == 0 {
                previous(info);
            }
        }));
    });
    INSIDE.with(|n| n.set(n.get() + 1));
    let result = catch_unwind(AssertUnwindSafe(f));
    INSIDE.with(|n| n.set(n.get() - 1));
    result.unwrap_or_else(|payload| {
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "no message".into());
        Err(IoError::data(
            path,
            what,
            format!("the decoder failed on this file ({message}): it is damaged, or uses a feature the decoder mishandles"),
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_the_files_error() {
        let p = Path::new("x.dcm");
        let err = contained::<()>(p, "PixelData", || {
            let v: Vec<u8> = Vec::new();
            let i = v.len() + 3;
            assert!(v.get(i).is_some(), "index {i} out of range");
            Ok(())
        })
        .unwrap_err();
        let text = err.to_string();
        assert!(text.contains("x.dcm") && text.contains("index 3 out of range"), "{text}");
        assert_eq!(contained(p, "PixelData", || Ok(7)).unwrap(), 7);
        assert!(contained::<()>(p, "x", || Err(IoError::data(p, "x", "plain"))).is_err());
    }
}
