//! The legacy `.vtk` reader (see the module doc of [`crate::vtk`]).

use std::path::Path;

use voxcast::volume::Volume;

use super::{image_geometry, legacy_type, read_bounded};
use crate::limits::{check_file_holds, Limits};
use crate::opened::Opened;
use crate::payload::clip;
use crate::raw::Endian;
use crate::scalar::{decode_scalars, parse_ascii, ScalarType};
use crate::IoError;

/// The format's name in messages.
pub const FORMAT: &str = "VTK legacy";

/// A cursor over the bytes of a legacy file: tokens, lines, and raw bytes.
struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Cursor<'a> {
    /// The next line (without its line end), or `None` at the end.
    fn line(&mut self) -> Option<&'a str> {
        if self.pos >= self.bytes.len() {
            return None;
        }
        let rest = &self.bytes[self.pos..];
        let end = rest.iter().position(|b| *b == b'\n').unwrap_or(rest.len());
        self.pos += (end + 1).min(rest.len());
        let line = &rest[..end];
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        Some(std::str::from_utf8(line).unwrap_or(""))
    }

    /// The next whitespace-separated token.
    fn token(&mut self) -> Option<&'a str> {
        while self.pos < self.bytes.len() && self.bytes[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < self.bytes.len() && !self.bytes[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        (self.pos > start)
            .then(|| std::str::from_utf8(&self.bytes[start..self.pos]).unwrap_or("\u{fffd}"))
    }

    /// The next token, without consuming it.
    fn peek(&mut self) -> Option<&'a str> {
        let here = self.pos;
        let t = self.token();
        self.pos = here;
        t
    }

    /// Skips to just after the end of the current line (where binary data starts).
    fn skip_line_end(&mut self) {
        while self.pos < self.bytes.len() && self.bytes[self.pos] != b'\n' {
            self.pos += 1;
        }
        self.pos = (self.pos + 1).min(self.bytes.len());
    }
}

/// Reads a legacy `.vtk` STRUCTURED_POINTS file.
pub fn read_legacy(path: &Path, limits: &Limits) -> Result<Opened, IoError> {
    let bytes = read_bounded(path, limits)?;
    let mut c = Cursor { bytes: &bytes, pos: 0 };
    let magic = c.line().unwrap_or("");
    if !magic.to_ascii_lowercase().starts_with("# vtk datafile version") {
        return Err(IoError::header(
            path,
            "magic",
            format!("'{}' is not '# vtk DataFile Version'", clip(magic)),
        ));
    }
    let _title = c.line().ok_or_else(|| truncated_header(path, "title"))?;
    let form = c.token().ok_or_else(|| truncated_header(path, "ASCII/BINARY"))?;
    let binary = match form.to_ascii_uppercase().as_str() {
        "ASCII" => false,
        "BINARY" => true,
        _ => {
            return Err(IoError::header(
                path,
                "file type",
                format!("'{}' is neither ASCII nor BINARY", clip(form)),
            ))
        }
    };
    expect(path, &mut c, "DATASET")?;
    let dataset = c.token().ok_or_else(|| truncated_header(path, "DATASET"))?;
    if !dataset.eq_ignore_ascii_case("STRUCTURED_POINTS") {
        return Err(IoError::unsupported_field(
            path,
            "DATASET",
            dataset,
            "only STRUCTURED_POINTS is read",
        ));
    }

    let mut dims: Option<[usize; 3]> = None;
    let mut spacing = [1.0; 3];
    let mut origin = [0.0; 3];
    let mut direction = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    // Geometry keywords, then the data sections.
    let points = loop {
        let key = c.token().ok_or_else(|| truncated_header(path, "POINT_DATA"))?;
        match key.to_ascii_uppercase().as_str() {
            "DIMENSIONS" => {
                let d: Vec<usize> = numbers(path, &mut c, "DIMENSIONS", 3)?;
                if d.contains(&0) {
                    return Err(IoError::header(
                        path,
                        "DIMENSIONS",
                        format!("{d:?} must all be at least 1"),
                    ));
                }
                dims = Some([d[0], d[1], d[2]]);
            }
            "SPACING" | "ASPECT_RATIO" => {
                let s: Vec<f64> = numbers(path, &mut c, key, 3)?;
                spacing = [s[0], s[1], s[2]];
            }
            "ORIGIN" => {
                let o: Vec<f64> = numbers(path, &mut c, "ORIGIN", 3)?;
                origin = [o[0], o[1], o[2]];
            }
            "DIRECTION" => {
                let d: Vec<f64> = numbers(path, &mut c, "DIRECTION", 9)?;
                direction = [[d[0], d[1], d[2]], [d[3], d[4], d[5]], [d[6], d[7], d[8]]];
            }
            "FIELD" => skip_field(path, &mut c, binary)?,
            "CELL_DATA" => {
                let d = dims.ok_or_else(|| {
                    IoError::header(path, "DIMENSIONS", "missing before CELL_DATA")
                })?;
                let n: u64 = number(path, &mut c, "CELL_DATA")?;
                let cells: u64 = d.iter().map(|x| (*x as u64 - 1).max(1)).product();
                if n != cells {
                    return Err(IoError::header(
                        path,
                        "CELL_DATA",
                        format!("{n} cells for dims {d:?} ({cells} expected)"),
                    ));
                }
                skip_attributes(path, &mut c, binary, n)?;
            }
            "POINT_DATA" => break number::<u64>(path, &mut c, "POINT_DATA")?,
            other => {
                return Err(IoError::header(
                    path,
                    "STRUCTURED_POINTS",
                    format!("unexpected keyword '{}'", clip(other)),
                ))
            }
        }
    };
    let dims = dims.ok_or_else(|| IoError::header(path, "DIMENSIONS", "missing"))?;
    let count: u64 = dims.iter().map(|d| *d as u64).product();
    if points != count {
        return Err(IoError::header(
            path,
            "POINT_DATA",
            format!("{points} points for dims {dims:?} ({count} expected)"),
        ));
    }
    if spacing.contains(&0.0) || spacing.iter().any(|s| !s.is_finite()) {
        return Err(IoError::header(
            path,
            "SPACING",
            format!("{spacing:?} must be finite and non-zero"),
        ));
    }
    limits.check_volume(path, dims, 1)?;
    let geometry = image_geometry(path, "SPACING", dims, spacing, direction, origin)?;

    // The scalars: skip other point attributes until SCALARS.
    let ty = loop {
        let key = c.peek().ok_or_else(|| IoError::header(path, "POINT_DATA", "no SCALARS"))?;
        match key.to_ascii_uppercase().as_str() {
            "SCALARS" => {
                c.token();
                let _name = c.token().ok_or_else(|| truncated_header(path, "SCALARS"))?;
                let ty = scalar_type(path, &mut c)?;
                limits.check_volume(path, dims, ty.size_bytes())?;
                if let Some(n) = c.peek().and_then(|t| t.parse::<u64>().ok()) {
                    c.token();
                    if n != 1 {
                        return Err(IoError::unsupported_field(
                            path,
                            "SCALARS",
                            format!("{n} components"),
                            "only one component is read",
                        ));
                    }
                }
                if c.peek().is_some_and(|t| t.eq_ignore_ascii_case("LOOKUP_TABLE")) {
                    c.token();
                    c.token().ok_or_else(|| truncated_header(path, "LOOKUP_TABLE"))?;
                }
                break ty;
            }
            _ => skip_attribute(path, &mut c, binary, count)?,
        }
    };
    let (data_bytes, endian) = read_array(path, &mut c, binary, ty, count, limits)?;
    let data = decode_scalars(&data_bytes, ty, endian);
    let volume = Volume::new(geometry, data)?;
    Ok(Opened::plain(volume, FORMAT))
}

fn truncated_header(path: &Path, field: &str) -> IoError {
    IoError::header(path, field, "the file ends before it")
}

fn expect(path: &Path, c: &mut Cursor, keyword: &str) -> Result<(), IoError> {
    match c.token() {
        Some(t) if t.eq_ignore_ascii_case(keyword) => Ok(()),
        Some(t) => Err(IoError::header(path, keyword, format!("expected, found '{}'", clip(t)))),
        None => Err(truncated_header(path, keyword)),
    }
}

fn number<T: std::str::FromStr>(path: &Path, c: &mut Cursor, field: &str) -> Result<T, IoError> {
    let t = c.token().ok_or_else(|| truncated_header(path, field))?;
    t.parse().map_err(|_| IoError::header(path, field, format!("'{}' is not a number", clip(t))))
}

fn numbers<T: std::str::FromStr>(
    path: &Path,
    c: &mut Cursor,
    field: &str,
    n: usize,
) -> Result<Vec<T>, IoError> {
    (0..n).map(|_| number(path, c, field)).collect()
}

fn scalar_type(path: &Path, c: &mut Cursor) -> Result<ScalarType, IoError> {
    let t = c.token().ok_or_else(|| truncated_header(path, "type"))?;
    legacy_type(t).ok_or_else(|| match t.to_ascii_lowercase().as_str() {
        "bit" => IoError::unsupported_field(path, "type", t, "bit arrays are not read"),
        _ => IoError::header(path, "type", format!("'{}' is not a VTK type", clip(t))),
    })
}

/// Reads `count` values of `ty` at the cursor (after the current line for binary data).
fn read_array(
    path: &Path,
    c: &mut Cursor,
    binary: bool,
    ty: ScalarType,
    count: u64,
    limits: &Limits,
) -> Result<(Vec<u8>, Endian), IoError> {
    let needed = count.saturating_mul(ty.size_bytes() as u64);
    limits.check_bytes(path, "the data", needed)?;
    if binary {
        c.skip_line_end();
        check_file_holds(path, "the file", c.bytes.len() as u64, c.pos as u64, needed)?;
        let start = c.pos;
        c.pos += needed as usize;
        Ok((c.bytes[start..c.pos].to_vec(), Endian::Big))
    } else {
        let rest = &c.bytes[c.pos..];
        let out = parse_ascii(rest, ty, count as usize)
            .map_err(|e| IoError::data(path, "ascii data", e.to_string()))?;
        Ok((out, Endian::Little))
    }
}

/// Skips a `FIELD name n` block: n arrays `name components tuples type` and their data.
fn skip_field(path: &Path, c: &mut Cursor, binary: bool) -> Result<(), IoError> {
    let _name = c.token().ok_or_else(|| truncated_header(path, "FIELD"))?;
    let arrays: u64 = number(path, c, "FIELD")?;
    for _ in 0..arrays {
        let _array = c.token().ok_or_else(|| truncated_header(path, "FIELD"))?;
        let components: u64 = number(path, c, "FIELD")?;
        let tuples: u64 = number(path, c, "FIELD")?;
        let ty = scalar_type(path, c)?;
        let n = components
            .checked_mul(tuples)
            .ok_or_else(|| IoError::header(path, "FIELD", "too many values"))?;
        skip_values(path, c, binary, ty, n)?;
    }
    Ok(())
}

/// Skips `n` values without keeping them.
fn skip_values(
    path: &Path,
    c: &mut Cursor,
    binary: bool,
    ty: ScalarType,
    n: u64,
) -> Result<(), IoError> {
    if binary {
        c.skip_line_end();
        let bytes = n.saturating_mul(ty.size_bytes() as u64);
        check_file_holds(path, "the file", c.bytes.len() as u64, c.pos as u64, bytes)?;
        c.pos += bytes as usize;
    } else {
        for _ in 0..n {
            c.token().ok_or_else(|| IoError::Truncated {
                path: path.into(),
                what: "ascii data".into(),
                expected: n,
                found: 0,
            })?;
        }
    }
    Ok(())
}

/// Skips one attribute array of a data section of `n` tuples (anything but the scalars we
/// want).
fn skip_attribute(path: &Path, c: &mut Cursor, binary: bool, n: u64) -> Result<(), IoError> {
    let key = c.token().ok_or_else(|| truncated_header(path, "attribute"))?;
    match key.to_ascii_uppercase().as_str() {
        "FIELD" => skip_field(path, c, binary),
        "SCALARS" => {
            let _name = c.token().ok_or_else(|| truncated_header(path, "SCALARS"))?;
            let ty = scalar_type(path, c)?;
            let mut comps = 1;
            if let Some(k) = c.peek().and_then(|t| t.parse::<u64>().ok()) {
                c.token();
                comps = k;
            }
            if c.peek().is_some_and(|t| t.eq_ignore_ascii_case("LOOKUP_TABLE")) {
                c.token();
                c.token();
            }
            skip_values(path, c, binary, ty, n.saturating_mul(comps))
        }
        "VECTORS" | "NORMALS" | "TENSORS" => {
            let _name = c.token().ok_or_else(|| truncated_header(path, key))?;
            let ty = scalar_type(path, c)?;
            let per = if key.eq_ignore_ascii_case("TENSORS") { 9 } else { 3 };
            skip_values(path, c, binary, ty, n.saturating_mul(per))
        }
        "TEXTURE_COORDINATES" => {
            let _name = c.token().ok_or_else(|| truncated_header(path, key))?;
            let dim: u64 = number(path, c, key)?;
            let ty = scalar_type(path, c)?;
            skip_values(path, c, binary, ty, n.saturating_mul(dim))
        }
        "COLOR_SCALARS" => {
            let _name = c.token().ok_or_else(|| truncated_header(path, key))?;
            let k: u64 = number(path, c, key)?;
            let ty = if binary { ScalarType::U8 } else { ScalarType::F32 };
            skip_values(path, c, binary, ty, n.saturating_mul(k))
        }
        "LOOKUP_TABLE" => {
            let _name = c.token().ok_or_else(|| truncated_header(path, key))?;
            let k: u64 = number(path, c, key)?;
            let ty = if binary { ScalarType::U8 } else { ScalarType::F32 };
            skip_values(path, c, binary, ty, k.saturating_mul(4))
        }
        "POINT_DATA" | "CELL_DATA" => Err(IoError::header(path, key, "no SCALARS before it")),
        other => {
            Err(IoError::header(path, "attribute", format!("unknown attribute '{}'", clip(other))))
        }
    }
}

/// Skips a whole CELL_DATA section of `n` cells, up to the POINT_DATA keyword.
fn skip_attributes(path: &Path, c: &mut Cursor, binary: bool, n: u64) -> Result<(), IoError> {
    while let Some(t) = c.peek() {
        if t.eq_ignore_ascii_case("POINT_DATA") {
            return Ok(());
        }
        skip_attribute(path, c, binary, n)?;
    }
    Err(IoError::unsupported_field(
        path,
        "CELL_DATA",
        "without POINT_DATA",
        "only point data is read",
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use voxcast::volume::VoxelData;

    fn write(name: &str, bytes: &[u8]) -> std::path::PathBuf {
        let p = std::env::temp_dir().join(format!("voxcast-vtk-{}-{name}", std::process::id()));
        std::fs::write(&p, bytes).unwrap();
        p
    }

    #[test]
    fn ascii_with_field_and_aspect_ratio() {
        let p = write("a.vtk", b"# vtk DataFile Version 3.0\ntitle\nASCII\nDATASET STRUCTURED_POINTS\nFIELD FieldData 1\nTIME 1 1 double\n0.5\nDIMENSIONS 2 2 1\nASPECT_RATIO 2 3 -1\nORIGIN 1 2 3\nPOINT_DATA 4\nVECTORS v float\n0 0 0 1 1 1 2 2 2 3 3 3\nSCALARS s short 1\n-1 2 300 -4\n");
        let o = read_legacy(&p, &Limits::default()).unwrap();
        assert_eq!(o.volume.data(), &VoxelData::I16(vec![-1, 2, 300, -4].into()));
        let g = o.volume.geometry();
        assert_eq!(g.spacing(), [2.0, 3.0, 1.0]);
        assert_eq!(g.direction()[2][2], -1.0);
        assert_eq!(g.origin(), [1.0, 2.0, 3.0]);
        std::fs::remove_file(p).unwrap();
    }

    #[test]
    fn binary_big_endian_float_with_lookup_table() {
        let mut b = b"# vtk DataFile Version 2.0\nt\nBINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 1 1\nSPACING 1 1 1\nORIGIN 0 0 0\nPOINT_DATA 2\nSCALARS s float\nLOOKUP_TABLE default\n".to_vec();
        b.extend_from_slice(&1.5f32.to_be_bytes());
        b.extend_from_slice(&(-2.0f32).to_be_bytes());
        let p = write("b.vtk", &b);
        let o = read_legacy(&p, &Limits::default()).unwrap();
        assert_eq!(o.volume.data(), &VoxelData::F32(vec![1.5, -2.0].into()));
        b.truncate(b.len() - 3);
        std::fs::write(&p, &b).unwrap();
        let e = read_legacy(&p, &Limits::default()).unwrap_err();
        assert!(matches!(e, IoError::Truncated { .. }), "{e}");
        std::fs::remove_file(p).unwrap();
    }

    #[test]
    fn other_datasets_are_refused() {
        let p = write(
            "c.vtk",
            b"# vtk DataFile Version 2.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 0 float\n",
        );
        let e = read_legacy(&p, &Limits::default()).unwrap_err();
        assert!(matches!(e, IoError::UnsupportedField { .. }), "{e}");
        std::fs::remove_file(p).unwrap();
    }
}
