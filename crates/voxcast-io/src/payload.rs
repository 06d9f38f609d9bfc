//! Reading the data part of a file: a run of values after a header, raw, compressed or as
//! text, with the skips the text formats (NRRD, MetaImage) allow. Shared by their readers;
//! every read is bounded by [`Limits`].

use std::fs::File;
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use crate::limits::{check_file_holds, Compression, Limits};
use crate::raw::Endian;
use crate::scalar::{parse_ascii, ScalarType};
use crate::IoError;

/// How the values are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// Binary, as in memory.
    Raw,
    /// Binary inside a compressed stream.
    Compressed(Compression),
    /// Whitespace-separated decimal numbers.
    Ascii,
    /// Two hexadecimal digits per byte, whitespace allowed between them.
    Hex,
}

/// Where the values start in a data file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Skip {
    /// Bytes of the file before anything else (an attached header).
    pub offset: u64,
    /// Lines to skip after `offset` (in the file, before any decompression).
    pub lines: u64,
    /// Bytes to skip after the lines: in the file for raw and text data, in the decompressed
    /// stream for compressed data. `None` means "the data ends at the end of the file" (or of
    /// the decompressed stream: NRRD's `byte skip: -1`; MetaImage's `HeaderSize = -1`).
    pub bytes: Option<u64>,
}

impl Skip {
    /// Data starting at byte `offset`.
    pub fn at(offset: u64) -> Skip {
        Skip { offset, lines: 0, bytes: Some(0) }
    }
}

/// The values a data file holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Values {
    /// The stored type.
    pub ty: ScalarType,
    /// How many values the file holds (where `Skip::bytes` is `None`, they end at its end).
    pub count: u64,
    /// How many of them to read, from the first (at most `count`).
    pub take: u64,
    /// What a compressed stream that holds more than `count` values after the skip means.
    pub surplus: Surplus,
}

/// What bytes after the values of a compressed stream (read from a byte skip ≥ 0) mean.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Surplus {
    /// Nothing: the values are the stream's first bytes after the skip (MetaIO reads what it
    /// needs).
    Ignored,
    /// The header is wrong about where the values start, and it is refused (NRRD: pynrrd
    /// refuses it; teem would read a data file's own header, a NIfTI's say, as voxels).
    Refused,
}

/// Reads the first `values.take` values of `values.ty` from `path` and returns their bytes
/// with the byte order they are in (text is returned little-endian).
pub fn read_values(
    path: &Path,
    skip: Skip,
    encoding: Encoding,
    values: Values,
    endian: Endian,
    limits: &Limits,
) -> Result<(Vec<u8>, Endian), IoError> {
    let ty = values.ty;
    let count = values.take.min(values.count);
    let size = ty.size_bytes() as u64;
    let needed = count.saturating_mul(size);
    let whole = values.count.saturating_mul(size);
    limits.check_bytes(path, "the data", needed)?;
    let mut file = File::open(path).map_err(|e| IoError::os(path, e))?;
    let file_len = file.metadata().map_err(|e| IoError::os(path, e))?.len();
    check_file_holds(path, "the file", file_len, 0, skip.offset)?;
    file.seek(SeekFrom::Start(skip.offset)).map_err(|e| IoError::os(path, e))?;
    let mut reader = BufReader::new(file);
    for _ in 0..skip.lines {
        if !skip_line(&mut reader).map_err(|e| IoError::os(path, e))? {
            return Err(IoError::Truncated {
                path: path.into(),
                what: "the file (while skipping lines)".into(),
                expected: file_len + 1,
                found: file_len,
            });
        }
    }
    let here = reader.stream_position().map_err(|e| IoError::os(path, e))?;
    match encoding {
        Encoding::Raw => {
            let start = match skip.bytes {
                Some(b) => here.saturating_add(b),
                None => {
                    // The data ends at the end of the file.
                    check_file_holds(path, "the file", file_len, here, whole)?;
                    file_len - whole
                }
            };
            check_file_holds(path, "the file", file_len, start, needed)?;
            reader.seek(SeekFrom::Start(start)).map_err(|e| IoError::os(path, e))?;
            let bytes = limits.read_exact(path, "the data", reader, needed)?;
            Ok((bytes, endian))
        }
        Encoding::Compressed(c) => {
            let Some(skip_bytes) = skip.bytes else {
                // The data ends at the end of the decompressed stream (NRRD's byte skip −1,
                // as teem and pynrrd read it): the whole stream, within the limits.
                let mut bytes = limits.decompress_all(path, c, reader)?;
                if (bytes.len() as u64) < whole {
                    return Err(IoError::Truncated {
                        path: path.into(),
                        what: format!("{} data", c.name()),
                        expected: whole,
                        found: bytes.len() as u64,
                    });
                }
                let start = bytes.len() - whole as usize;
                bytes.drain(..start);
                bytes.truncate(needed as usize);
                return Ok((bytes, endian));
            };
            let total = needed.saturating_add(skip_bytes);
            limits.check_bytes(path, c.name(), total)?;
            if values.surplus == Surplus::Ignored {
                let mut bytes = limits.decompress(path, c, reader, total)?;
                bytes.drain(..skip_bytes as usize);
                return Ok((bytes, endian));
            }
            let (mut bytes, rest) = limits.decompress_counting_rest(path, c, reader, total)?;
            let holds = total.saturating_add(rest);
            let extra = (needed + rest).saturating_sub(whole);
            if extra > 0 {
                let at_most = if rest >= limits.max_bytes { "at least " } else { "" };
                return Err(IoError::data(
                    path,
                    c.name(),
                    format!(
                        "holds {at_most}{holds} bytes, {at_most}{extra} more than a byte skip \
                         of {skip_bytes} and {} values of {} need (a header before them?): set \
                         `byte skip: -1` in the header to read the last bytes, or the byte \
                         skip to where the values start",
                        values.count,
                        ty.name()
                    ),
                ));
            }
            bytes.drain(..skip_bytes as usize);
            Ok((bytes, endian))
        }
        Encoding::Ascii | Encoding::Hex => {
            if let Some(b) = skip.bytes {
                check_file_holds(path, "the file", file_len, here, b)?;
                reader.seek(SeekFrom::Current(b as i64)).map_err(|e| IoError::os(path, e))?;
            }
            let what = if encoding == Encoding::Ascii { "ascii data" } else { "hex data" };
            let text = limits.read_to_end(path, what, reader)?;
            let bytes = if encoding == Encoding::Ascii {
                parse_ascii(&text, ty, count as usize)
                    .map_err(|e| IoError::data(path, what, e.to_string()))?
            } else {
                let bytes = parse_hex(&text, needed).map_err(|m| IoError::data(path, what, m))?;
                return Ok((bytes, endian));
            };
            Ok((bytes, Endian::Little))
        }
    }
}

/// Up to 40 characters of `s`, for messages.
pub(crate) fn clip(s: &str) -> String {
    // Control characters (a newline in a damaged header) escaped: a message stays one line.
    let shown = |c: char| -> String {
        if c.is_control() {
            c.escape_default().collect()
        } else {
            c.to_string()
        }
    };
    let text: String = s.chars().take(40).map(shown).collect();
    if s.chars().count() > 40 {
        format!("{text}…")
    } else {
        text
    }
}

/// Skips one line (through its `\n`) without keeping it; false at the end of the file.
fn skip_line(reader: &mut impl BufRead) -> std::io::Result<bool> {
    loop {
        let buf = reader.fill_buf()?;
        if buf.is_empty() {
            return Ok(false);
        }
        if let Some(i) = buf.iter().position(|b| *b == b'\n') {
            reader.consume(i + 1);
            return Ok(true);
        }
        let n = buf.len();
        reader.consume(n);
    }
}

/// `needed` bytes from hexadecimal text (pairs of digits, whitespace anywhere).
fn parse_hex(text: &[u8], needed: u64) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity((needed as usize).min(text.len() / 2 + 1));
    let mut digits = text.iter().filter(|b| !b.is_ascii_whitespace());
    while (out.len() as u64) < needed {
        let (Some(hi), Some(lo)) = (digits.next(), digits.next()) else {
            return Err(format!("{} bytes found, {needed} expected", out.len()));
        };
        let value = |d: u8| {
            (d as char).to_digit(16).ok_or_else(|| format!("'{}' is not a hex digit", d as char))
        };
        out.push((value(*hi)? * 16 + value(*lo)?) as u8);
    }
    Ok(out)
}

/// Reads a text header: lines from the start of `path` while `more(line)` says so, at most
/// [`crate::limits::MAX_HEADER_BYTES`] in all. Returns the lines (without their line ends)
/// and the byte offset just after the last line read.
pub fn read_header_lines(
    path: &Path,
    mut more: impl FnMut(usize, &str) -> bool,
) -> Result<(Vec<String>, u64), IoError> {
    let file = File::open(path).map_err(|e| IoError::os(path, e))?;
    let mut reader = BufReader::new(file).take(crate::limits::MAX_HEADER_BYTES);
    let mut lines = Vec::new();
    let mut offset = 0u64;
    let mut buf = Vec::new();
    loop {
        buf.clear();
        let n = reader.read_until(b'\n', &mut buf).map_err(|e| IoError::os(path, e))?;
        if n == 0 {
            if reader.limit() == 0 {
                return Err(IoError::header(
                    path,
                    "header",
                    format!("longer than {} bytes", crate::limits::MAX_HEADER_BYTES),
                ));
            }
            break;
        }
        offset += n as u64;
        let mut line = &buf[..];
        if line.ends_with(b"\n") {
            line = &line[..line.len() - 1];
        }
        if line.ends_with(b"\r") {
            line = &line[..line.len() - 1];
        }
        let text = String::from_utf8_lossy(line).into_owned();
        let keep_going = more(lines.len(), &text);
        lines.push(text);
        if !keep_going {
            break;
        }
    }
    Ok((lines, offset))
}

/// Expands a `printf`-style pattern with one integer conversion (`%d`, `%03d`, `%i`, `%u`)
/// for `min`, `min + step`, … up to `max` inclusive (down to it for a negative step).
pub fn expand_pattern(
    path: &Path,
    field: &str,
    pattern: &str,
    min: i64,
    max: i64,
    step: i64,
) -> Result<Vec<String>, IoError> {
    let bad = |m: &str| IoError::header(path, field, m.to_string());
    if step == 0 || (step > 0 && min > max) || (step < 0 && min < max) {
        return Err(bad("the step does not go from min to max"));
    }
    let count = (max - min) / step + 1;
    if count as u64 > crate::limits::MAX_HEADER_BYTES {
        return Err(bad("too many files"));
    }
    let start = pattern.find('%').ok_or_else(|| bad("no %d in the pattern"))?;
    let rest = &pattern[start + 1..];
    let spec_len = rest.find(|c: char| !(c.is_ascii_digit() || c == '-' || c == '+' || c == ' '));
    let Some(spec_len) = spec_len else { return Err(bad("an unfinished % conversion")) };
    let conv = rest.as_bytes()[spec_len];
    if !matches!(conv, b'd' | b'i' | b'u') || rest[spec_len + 1..].contains('%') {
        return Err(bad("the pattern must have exactly one %d conversion"));
    }
    let flags = &rest[..spec_len];
    let zero = flags.starts_with('0');
    let width: usize = flags.trim_start_matches(['0', '-', '+', ' ']).parse().unwrap_or(0);
    let (before, after) = (&pattern[..start], &rest[spec_len + 1..]);
    Ok((0..count)
        .map(|n| {
            let v = min + n * step;
            let num = if zero { format!("{v:0width$}") } else { format!("{v:width$}") };
            format!("{before}{num}{after}")
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_expand_like_printf() {
        let p = Path::new("h");
        assert_eq!(expand_pattern(p, "f", "q.%d", 1, 3, 1).unwrap(), ["q.1", "q.2", "q.3"]);
        assert_eq!(
            expand_pattern(p, "f", "s%03d.raw", 4, 0, -2).unwrap(),
            ["s004.raw", "s002.raw", "s000.raw"]
        );
        assert!(expand_pattern(p, "f", "s%s", 1, 2, 1).is_err());
        assert!(expand_pattern(p, "f", "s%d", 1, 2, 0).is_err());
    }

    #[test]
    fn hex_decodes() {
        assert_eq!(parse_hex(b"0a ff\n10", 3).unwrap(), vec![10, 255, 16]);
        assert!(parse_hex(b"0a f", 2).is_err());
    }
}
