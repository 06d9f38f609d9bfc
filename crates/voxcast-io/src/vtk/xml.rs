//! The XML ImageData `.vti` reader (see the module doc of [`crate::vtk`]), with a small XML
//! scanner of its own: the file may hold raw binary after `<AppendedData>`, which no XML
//! parser accepts, so the markup before it is scanned and the bytes after `_` are taken as
//! they are.

use std::path::Path;

use voxcast::volume::Volume;

use super::{image_geometry, read_bounded, xml_type};
use crate::limits::{Compression, Limits};
use crate::opened::Opened;
use crate::payload::clip;
use crate::raw::Endian;
use crate::scalar::{decode_scalars, parse_ascii, ScalarType};
use crate::IoError;

/// The format's name in messages.
pub const FORMAT: &str = "VTK XML ImageData";

/// An element of the markup: its name, attributes, nesting depth, and the byte range of its
/// text content (up to its first child or its end tag).
#[derive(Debug, Clone)]
struct Element {
    name: String,
    attrs: Vec<(String, String)>,
    depth: usize,
    text: (usize, usize),
}

impl Element {
    fn attr(&self, name: &str) -> Option<&str> {
        self.attrs.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
    }
}

/// The scanned markup: the elements in document order, and where the appended data starts
/// (just after the `_` that follows `<AppendedData …>`).
struct Markup {
    elements: Vec<Element>,
    appended: Option<(usize, String)>,
}

/// Scans the markup of `bytes`.
fn scan(path: &Path, bytes: &[u8]) -> Result<Markup, IoError> {
    let bad = |m: String| IoError::header(path, "XML", m);
    let mut elements: Vec<Element> = Vec::new();
    let mut open: Vec<usize> = Vec::new();
    let mut i = 0;
    let find = |from: usize, pat: &[u8]| {
        bytes[from..].windows(pat.len()).position(|w| w == pat).map(|p| p + from)
    };
    while let Some(lt) = bytes[i..].iter().position(|b| *b == b'<').map(|p| p + i) {
        // Text before this tag ends the text of the innermost open element.
        if let Some(&top) = open.last() {
            if elements[top].text.1 == usize::MAX {
                elements[top].text.1 = lt;
            }
        }
        let rest = &bytes[lt..];
        if rest.starts_with(b"<?") {
            i = find(lt, b"?>").ok_or_else(|| bad("unterminated <?".into()))? + 2;
        } else if rest.starts_with(b"<!--") {
            i = find(lt, b"-->").ok_or_else(|| bad("unterminated comment".into()))? + 3;
        } else if rest.starts_with(b"<!") {
            i = find(lt, b">").ok_or_else(|| bad("unterminated <!".into()))? + 1;
        } else if rest.starts_with(b"</") {
            let gt = find(lt, b">").ok_or_else(|| bad("unterminated end tag".into()))?;
            let name = String::from_utf8_lossy(&bytes[lt + 2..gt]).trim().to_string();
            let top =
                open.pop().ok_or_else(|| bad(format!("</{}> closes nothing", clip(&name))))?;
            if elements[top].name != name {
                return Err(bad(format!("</{}> closes <{}>", clip(&name), elements[top].name)));
            }
            i = gt + 1;
        } else {
            let (element, end, self_closing) = start_tag(path, bytes, lt, open.len())?;
            let name = element.name.clone();
            elements.push(element);
            if name == "AppendedData" {
                let us = bytes[end..].iter().position(|b| *b == b'_').map(|p| p + end);
                let us = us.ok_or_else(|| {
                    bad("<AppendedData> without the '_' that starts its data".into())
                })?;
                let encoding =
                    elements.last().and_then(|e| e.attr("encoding")).unwrap_or("raw").to_string();
                return Ok(Markup { elements, appended: Some((us + 1, encoding)) });
            }
            if !self_closing {
                open.push(elements.len() - 1);
            }
            i = end;
        }
    }
    if let Some(&top) = open.last() {
        return Err(bad(format!("<{}> is not closed (the file ends first)", elements[top].name)));
    }
    Ok(Markup { elements, appended: None })
}

/// Parses the start tag at `lt`: the element, the byte after its `>`, and whether it closes
/// itself.
fn start_tag(
    path: &Path,
    bytes: &[u8],
    lt: usize,
    depth: usize,
) -> Result<(Element, usize, bool), IoError> {
    let bad = |m: String| IoError::header(path, "XML", m);
    let mut i = lt + 1;
    let name_end = bytes[i..]
        .iter()
        .position(|b| b.is_ascii_whitespace() || *b == b'>' || *b == b'/')
        .map(|p| p + i)
        .ok_or_else(|| bad("unterminated tag".into()))?;
    let name = String::from_utf8_lossy(&bytes[i..name_end]).into_owned();
    if name.is_empty() {
        return Err(bad("a tag without a name".into()));
    }
    i = name_end;
    let mut attrs = Vec::new();
    loop {
        while i < bytes.len() && bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        match bytes.get(i) {
            None => return Err(bad(format!("<{}> is not closed", clip(&name)))),
            Some(b'>') => {
                let e = Element { name, attrs, depth, text: (i + 1, usize::MAX) };
                return Ok((e, i + 1, false));
            }
            Some(b'/') if bytes.get(i + 1) == Some(&b'>') => {
                let e = Element { name, attrs, depth, text: (i + 2, i + 2) };
                return Ok((e, i + 2, true));
            }
            Some(_) => {
                let eq = bytes[i..].iter().position(|b| *b == b'=').map(|p| p + i);
                let eq = eq.ok_or_else(|| {
                    bad(format!("an attribute of <{}> without a value", clip(&name)))
                })?;
                let key = String::from_utf8_lossy(&bytes[i..eq]).trim().to_string();
                let mut j = eq + 1;
                while j < bytes.len() && bytes[j].is_ascii_whitespace() {
                    j += 1;
                }
                let quote = *bytes.get(j).ok_or_else(|| bad("unterminated attribute".into()))?;
                if quote != b'"' && quote != b'\'' {
                    return Err(bad(format!(
                        "attribute {} of <{}> is not quoted",
                        clip(&key),
                        clip(&name)
                    )));
                }
                let close = bytes[j + 1..].iter().position(|b| *b == quote).map(|p| p + j + 1);
                let close = close.ok_or_else(|| bad("unterminated attribute value".into()))?;
                let value = unescape(&String::from_utf8_lossy(&bytes[j + 1..close]));
                attrs.push((key, value));
                i = close + 1;
            }
        }
    }
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

/// Decodes base64, ignoring whitespace; padded segments may follow one another (VTK encodes
/// a header and its data separately). Stops at the first byte that is not base64.
fn base64_decode(text: &[u8], max_out: usize) -> Result<Vec<u8>, String> {
    fn value(c: u8) -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => (c - b'A') as u32,
            b'a'..=b'z' => (c - b'a' + 26) as u32,
            b'0'..=b'9' => (c - b'0' + 52) as u32,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        })
    }
    let mut out = Vec::with_capacity((text.len() / 4 * 3).min(max_out));
    let mut quad = [0u8; 4];
    let mut n = 0;
    for &c in text {
        if c.is_ascii_whitespace() {
            continue;
        }
        if c != b'=' && value(c).is_none() {
            break;
        }
        quad[n] = c;
        n += 1;
        if n < 4 {
            continue;
        }
        n = 0;
        let pads = quad.iter().rev().take_while(|c| **c == b'=').count();
        if pads > 2 || quad[..4 - pads].contains(&b'=') {
            return Err("misplaced '=' padding".into());
        }
        let mut v = 0u32;
        for (k, c) in quad.iter().enumerate() {
            v |= value(*c).unwrap_or(0) << (18 - 6 * k);
        }
        let bytes = [(v >> 16) as u8, (v >> 8) as u8, v as u8];
        out.extend_from_slice(&bytes[..3 - pads]);
        if out.len() >= max_out {
            out.truncate(max_out);
            return Ok(out);
        }
    }
    if n != 0 {
        return Err("the base64 text ends in the middle of a group".into());
    }
    Ok(out)
}

/// How the binary arrays of the file are framed.
#[derive(Debug, Clone, Copy)]
struct Framing {
    endian: Endian,
    header_u64: bool,
    compressor: Option<Compressor>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Compressor {
    Zlib,
    Lz4,
}

impl Framing {
    fn header_size(&self) -> usize {
        if self.header_u64 {
            8
        } else {
            4
        }
    }

    /// The integer at `at` of a header (`None` when `bytes` is too short).
    fn int(&self, bytes: &[u8], at: usize) -> Option<u64> {
        let n = self.header_size();
        let b = bytes.get(at..at + n)?;
        Some(match (self.header_u64, self.endian) {
            (true, Endian::Little) => u64::from_le_bytes(b.try_into().ok()?),
            (true, Endian::Big) => u64::from_be_bytes(b.try_into().ok()?),
            (false, Endian::Little) => u32::from_le_bytes(b.try_into().ok()?) as u64,
            (false, Endian::Big) => u32::from_be_bytes(b.try_into().ok()?) as u64,
        })
    }

    /// Decodes one binary array (header then data) from `bytes` into `needed` bytes.
    fn decode(
        &self,
        path: &Path,
        bytes: &[u8],
        needed: u64,
        limits: &Limits,
    ) -> Result<Vec<u8>, IoError> {
        let hs = self.header_size();
        let short = |expected: u64| IoError::Truncated {
            path: path.into(),
            what: "the DataArray".into(),
            expected,
            found: bytes.len() as u64,
        };
        let Some(compressor) = self.compressor else {
            let size = self.int(bytes, 0).ok_or_else(|| short(hs as u64))?;
            if size < needed {
                return Err(IoError::header(
                    path,
                    "DataArray",
                    format!("holds {size} bytes, {needed} needed"),
                ));
            }
            let end = (hs as u64).saturating_add(needed);
            if (bytes.len() as u64) < end {
                return Err(short(end));
            }
            return Ok(bytes[hs..end as usize].to_vec());
        };
        let blocks = self.int(bytes, 0).ok_or_else(|| short(3 * hs as u64))?;
        let block_size = self.int(bytes, hs).ok_or_else(|| short(3 * hs as u64))?;
        let last = self.int(bytes, 2 * hs).ok_or_else(|| short(3 * hs as u64))?;
        let table = 3u64.saturating_add(blocks).saturating_mul(hs as u64);
        if (bytes.len() as u64) < table {
            return Err(short(table));
        }
        let total = match blocks {
            0 => 0,
            b => (b - 1).saturating_mul(block_size).saturating_add(if last == 0 {
                block_size
            } else {
                last
            }),
        };
        if total < needed {
            return Err(IoError::header(
                path,
                "DataArray",
                format!("its blocks hold {total} bytes, {needed} needed"),
            ));
        }
        limits.check_bytes(path, "the DataArray", total)?;
        let mut out = Vec::with_capacity((needed as usize).min(64 << 20));
        let mut at = table as usize;
        for b in 0..blocks {
            if out.len() as u64 >= needed {
                break;
            }
            let csize = self.int(bytes, (3 + b as usize) * hs).expect("table checked");
            let usize_ = if b + 1 == blocks && last != 0 { last } else { block_size };
            let end = (at as u64).saturating_add(csize);
            if (bytes.len() as u64) < end {
                return Err(short(end));
            }
            let block = &bytes[at..end as usize];
            match compressor {
                Compressor::Zlib => {
                    out.extend(limits.decompress(path, Compression::Zlib, block, usize_)?);
                }
                Compressor::Lz4 => {
                    // An LZ4 block expands at most 255 times: refuse to allocate more.
                    if usize_ > csize.saturating_mul(255).saturating_add(16) {
                        return Err(IoError::data(
                            path,
                            "lz4 data",
                            format!("a {csize}-byte block cannot hold {usize_} bytes"),
                        ));
                    }
                    let d = lz4_flex::block::decompress(block, usize_ as usize)
                        .map_err(|e| IoError::data(path, "lz4 data", e.to_string()))?;
                    if d.len() as u64 != usize_ {
                        return Err(IoError::Truncated {
                            path: path.into(),
                            what: "lz4 data".into(),
                            expected: usize_,
                            found: d.len() as u64,
                        });
                    }
                    out.extend(d);
                }
            }
            at = end as usize;
        }
        out.truncate(needed as usize);
        Ok(out)
    }
}

fn numbers<const N: usize>(
    path: &Path,
    field: &str,
    v: Option<&str>,
    default: [f64; N],
) -> Result<[f64; N], IoError> {
    let Some(v) = v else { return Ok(default) };
    let values: Option<Vec<f64>> = v.split_whitespace().map(|w| w.parse::<f64>().ok()).collect();
    values
        .filter(|x| x.iter().all(|v| v.is_finite()))
        .and_then(|x| <[f64; N]>::try_from(x).ok())
        .ok_or_else(|| IoError::header(path, field, format!("'{}' is not {N} numbers", clip(v))))
}

fn extent(path: &Path, field: &str, v: Option<&str>) -> Result<[i64; 6], IoError> {
    let v = v.ok_or_else(|| IoError::header(path, field, "missing"))?;
    let values: Option<Vec<i64>> = v.split_whitespace().map(|w| w.parse::<i64>().ok()).collect();
    let e = values
        .and_then(|x| <[i64; 6]>::try_from(x).ok())
        .ok_or_else(|| IoError::header(path, field, format!("'{}' is not 6 integers", clip(v))))?;
    for a in 0..3 {
        if e[2 * a + 1] < e[2 * a] || e[2 * a + 1] - e[2 * a] >= 1 << 40 {
            return Err(IoError::header(
                path,
                field,
                format!("'{}' is not a valid extent", clip(v)),
            ));
        }
    }
    Ok(e)
}

fn extent_dims(e: &[i64; 6]) -> [usize; 3] {
    [(e[1] - e[0] + 1) as usize, (e[3] - e[2] + 1) as usize, (e[5] - e[4] + 1) as usize]
}

/// Reads an XML ImageData `.vti` file.
pub fn read_vti(path: &Path, limits: &Limits) -> Result<Opened, IoError> {
    let bytes = read_bounded(path, limits)?;
    let markup = scan(path, &bytes)?;
    let find = |name: &str| markup.elements.iter().find(|e| e.name == name);
    let file = find("VTKFile").ok_or_else(|| IoError::header(path, "VTKFile", "missing"))?;
    match file.attr("type") {
        Some("ImageData") => {}
        Some(other) => {
            return Err(IoError::unsupported_field(
                path,
                "VTKFile type",
                other,
                "only ImageData is read",
            ))
        }
        None => return Err(IoError::header(path, "VTKFile type", "missing")),
    }
    let endian = match file.attr("byte_order").unwrap_or("LittleEndian") {
        "LittleEndian" => Endian::Little,
        "BigEndian" => Endian::Big,
        other => {
            return Err(IoError::header(
                path,
                "byte_order",
                format!("'{}' is not LittleEndian or BigEndian", clip(other)),
            ))
        }
    };
    let header_u64 = match file.attr("header_type").unwrap_or("UInt32") {
        "UInt32" => false,
        "UInt64" => true,
        other => {
            return Err(IoError::unsupported_field(
                path,
                "header_type",
                other,
                "UInt32 and UInt64 are",
            ))
        }
    };
    let compressor = match file.attr("compressor") {
        None | Some("") => None,
        Some("vtkZLibDataCompressor") => Some(Compressor::Zlib),
        Some("vtkLZ4DataCompressor") => Some(Compressor::Lz4),
        Some(other) => {
            return Err(IoError::unsupported_field(
                path,
                "compressor",
                other,
                "vtkZLibDataCompressor and vtkLZ4DataCompressor are",
            ))
        }
    };
    let framing = Framing { endian, header_u64, compressor };
    let image = find("ImageData").ok_or_else(|| IoError::header(path, "ImageData", "missing"))?;
    let whole = extent(path, "WholeExtent", image.attr("WholeExtent"))?;
    let dims = extent_dims(&whole);
    limits.check_volume(path, dims, 1)?;
    let origin = numbers(path, "Origin", image.attr("Origin"), [0.0; 3])?;
    let spacing = numbers(path, "Spacing", image.attr("Spacing"), [1.0; 3])?;
    let d = numbers(
        path,
        "Direction",
        image.attr("Direction"),
        [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
    )?;
    let direction = [[d[0], d[1], d[2]], [d[3], d[4], d[5]], [d[6], d[7], d[8]]];
    if spacing.contains(&0.0) {
        return Err(IoError::header(path, "Spacing", format!("{spacing:?} must be non-zero")));
    }
    // VTK places voxel (i, j, k) of the extent at Origin + D·(i·sx, j·sy, k·sz).
    let mut first = origin;
    for (r, f) in first.iter_mut().enumerate() {
        for a in 0..3 {
            *f += direction[r][a] * whole[2 * a] as f64 * spacing[a];
        }
    }
    let geometry = image_geometry(path, "Spacing", dims, spacing, direction, first)?;

    // Each piece's active point scalars.
    let pieces: Vec<usize> =
        (0..markup.elements.len()).filter(|i| markup.elements[*i].name == "Piece").collect();
    if pieces.is_empty() {
        return Err(IoError::header(path, "Piece", "missing"));
    }
    let mut ty: Option<ScalarType> = None;
    let mut out: Vec<u8> = Vec::new();
    for (n, &p) in pieces.iter().enumerate() {
        let piece = &markup.elements[p];
        let pe = extent(path, "Piece Extent", piece.attr("Extent"))?;
        for a in 0..3 {
            if pe[2 * a] < whole[2 * a] || pe[2 * a + 1] > whole[2 * a + 1] {
                return Err(IoError::header(path, "Piece Extent", "lies outside the WholeExtent"));
            }
        }
        let array = active_scalars(path, &markup, p)?;
        let t = array_type(path, array)?;
        if ty.is_some_and(|t0| t0 != t) {
            return Err(IoError::header(path, "DataArray type", "differs between pieces"));
        }
        if n == 0 {
            limits.check_volume(path, dims, t.size_bytes())?;
        }
        ty = Some(t);
        let pdims = extent_dims(&pe);
        let count: u64 = pdims.iter().map(|d| *d as u64).product();
        let needed = count * t.size_bytes() as u64;
        let (mut data, data_endian) =
            array_bytes(path, &bytes, &markup, array, framing, t, count, needed, limits)?;
        if data_endian == Endian::Big && t.size_bytes() > 1 {
            // Pieces may differ in format: bring every one to little-endian order.
            for value in data.chunks_exact_mut(t.size_bytes()) {
                value.reverse();
            }
        }
        if pieces.len() == 1 && pe == whole {
            out = data;
        } else {
            place(&mut out, &data, t.size_bytes(), dims, &whole, &pe);
        }
        if n + 1 == pieces.len() {
            let voxels = decode_scalars(&out, t, Endian::Little);
            drop(out);
            let volume = Volume::new(geometry, voxels)?;
            return Ok(Opened::plain(volume, FORMAT));
        }
    }
    unreachable!("the loop returns at its last piece")
}

/// Copies a piece's values into the whole extent.
fn place(
    out: &mut Vec<u8>,
    data: &[u8],
    size: usize,
    dims: [usize; 3],
    whole: &[i64; 6],
    pe: &[i64; 6],
) {
    if out.is_empty() {
        out.resize(dims.iter().product::<usize>() * size, 0);
    }
    let pd = extent_dims(pe);
    let row = pd[0] * size;
    for k in 0..pd[2] {
        for j in 0..pd[1] {
            let (gi, gj, gk) = (
                (pe[0] - whole[0]) as usize,
                (pe[2] - whole[2]) as usize + j,
                (pe[4] - whole[4]) as usize + k,
            );
            let dst = (gi + dims[0] * (gj + dims[1] * gk)) * size;
            let src = (j + pd[1] * k) * row;
            out[dst..dst + row].copy_from_slice(&data[src..src + row]);
        }
    }
}

/// The active scalars `DataArray` of the piece at element `p`.
fn active_scalars<'a>(path: &Path, markup: &'a Markup, p: usize) -> Result<&'a Element, IoError> {
    let depth = markup.elements[p].depth;
    let inside = markup.elements[p + 1..].iter().take_while(|e| e.depth > depth);
    let mut point_data = None;
    let mut has_cells = false;
    for (i, e) in inside.clone().enumerate() {
        if e.name == "PointData" && e.depth == depth + 1 {
            point_data = Some((i, e));
        }
        if e.name == "CellData"
            && markup.elements.get(p + 1 + i + 1).is_some_and(|c| c.depth > e.depth)
        {
            has_cells = true;
        }
    }
    let cells_only = || {
        IoError::unsupported_field(path, "CellData", "without PointData", "only point data is read")
    };
    let Some((i, pd)) = point_data else {
        return Err(if has_cells {
            cells_only()
        } else {
            IoError::header(path, "PointData", "missing")
        });
    };
    let arrays: Vec<&Element> = markup.elements[p + 1 + i + 1..]
        .iter()
        .take_while(|e| e.depth > pd.depth)
        .filter(|e| e.name == "DataArray" && e.depth == pd.depth + 1)
        .collect();
    if arrays.is_empty() && has_cells {
        // An empty <PointData/> beside the values in <CellData> (pyvista's channels.vti).
        return Err(cells_only());
    }
    let wanted = pd.attr("Scalars");
    let array = match wanted {
        Some(name) => arrays.iter().find(|a| a.attr("Name") == Some(name)).or(arrays.first()),
        None => arrays.first(),
    };
    let array = *array.ok_or_else(|| IoError::header(path, "PointData", "has no DataArray"))?;
    let components = array.attr("NumberOfComponents").unwrap_or("1");
    if components != "1" {
        return Err(IoError::unsupported_field(
            path,
            "NumberOfComponents",
            components,
            "only one component is read",
        ));
    }
    Ok(array)
}

fn array_type(path: &Path, array: &Element) -> Result<ScalarType, IoError> {
    let t = array.attr("type").ok_or_else(|| IoError::header(path, "DataArray type", "missing"))?;
    xml_type(t).ok_or_else(|| match t {
        "Bit" => IoError::unsupported_field(path, "DataArray type", t, "bit arrays are not read"),
        _ => IoError::header(path, "DataArray type", format!("'{}' is not a VTK type", clip(t))),
    })
}

/// The bytes of an array's values (in `framing.endian`, or little-endian for ascii).
#[allow(clippy::too_many_arguments)]
fn array_bytes(
    path: &Path,
    bytes: &[u8],
    markup: &Markup,
    array: &Element,
    framing: Framing,
    ty: ScalarType,
    count: u64,
    needed: u64,
    limits: &Limits,
) -> Result<(Vec<u8>, Endian), IoError> {
    let text = || {
        let (a, b) = array.text;
        &bytes[a..b.min(bytes.len()).max(a)]
    };
    let b64 =
        |t: &[u8]| base64_decode(t, usize::MAX).map_err(|m| IoError::data(path, "base64 data", m));
    match array.attr("format").unwrap_or("ascii") {
        "ascii" => {
            let v = parse_ascii(text(), ty, count as usize)
                .map_err(|e| IoError::data(path, "ascii data", e.to_string()))?;
            Ok((v, Endian::Little))
        }
        "binary" => Ok((framing.decode(path, &b64(text())?, needed, limits)?, framing.endian)),
        "appended" => {
            let (start, encoding) = markup.appended.as_ref().ok_or_else(|| {
                IoError::header(path, "AppendedData", "missing for a format=\"appended\" array")
            })?;
            let offset: u64 = array
                .attr("offset")
                .and_then(|o| o.trim().parse().ok())
                .ok_or_else(|| IoError::header(path, "offset", "missing or not a number"))?;
            let at = (*start as u64).saturating_add(offset);
            if at > bytes.len() as u64 {
                return Err(IoError::Truncated {
                    path: path.into(),
                    what: "the appended data".into(),
                    expected: at,
                    found: bytes.len() as u64,
                });
            }
            let data = &bytes[at as usize..];
            match encoding.as_str() {
                "raw" => Ok((framing.decode(path, data, needed, limits)?, framing.endian)),
                "base64" => {
                    Ok((framing.decode(path, &b64(data)?, needed, limits)?, framing.endian))
                }
                other => Err(IoError::unsupported_field(
                    path,
                    "AppendedData encoding",
                    other,
                    "raw and base64 are",
                )),
            }
        }
        other => Err(IoError::unsupported_field(
            path,
            "DataArray format",
            other,
            "ascii, binary and appended are",
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;
    use voxcast::volume::VoxelData;

    fn b64(bytes: &[u8]) -> String {
        const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut s = String::new();
        for c in bytes.chunks(3) {
            let v = (c[0] as u32) << 16
                | (*c.get(1).unwrap_or(&0) as u32) << 8
                | *c.get(2).unwrap_or(&0) as u32;
            for k in 0..4 {
                s.push(if k <= c.len() {
                    A[(v >> (18 - 6 * k) & 63) as usize] as char
                } else {
                    '='
                });
            }
        }
        s
    }

    fn write(name: &str, bytes: &[u8]) -> std::path::PathBuf {
        let p = std::env::temp_dir().join(format!("voxcast-vti-{}-{name}", std::process::id()));
        std::fs::write(&p, bytes).unwrap();
        p
    }

    fn doc(attrs: &str, array: &str, extent: &str, tail: &str) -> Vec<u8> {
        format!("<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\" {attrs}>\n<ImageData WholeExtent=\"{extent}\" Origin=\"1 2 3\" Spacing=\"0.5 1 2\">\n<Piece Extent=\"{extent}\">\n<PointData Scalars=\"s\">\n<DataArray type=\"Float32\" Name=\"other\" format=\"ascii\">9 9 9 9</DataArray>\n{array}\n</PointData>\n<CellData/>\n</Piece>\n</ImageData>\n{tail}")
            .into_bytes()
    }

    #[test]
    fn base64_segments_concatenate() {
        assert_eq!(base64_decode(b"AQID", 99).unwrap(), [1, 2, 3]);
        assert_eq!(base64_decode(b"AQ==AgM=", 99).unwrap(), [1, 2, 3]);
        assert_eq!(
            base64_decode(b"AQ==\n Ag", 99).unwrap_err(),
            "the base64 text ends in the middle of a group"
        );
        assert!(base64_decode(b"A=QI", 99).is_err());
    }

    #[test]
    fn ascii_binary_zlib_lz4_and_appended() {
        let values: [i16; 4] = [-3, 0, 7, 300];
        let raw: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let expect = VoxelData::I16(values.to_vec().into());
        // ascii, extent not starting at 0
        let p = write(
            "a.vti",
            &doc(
                "byte_order=\"LittleEndian\"",
                "<DataArray type=\"Int16\" Name=\"s\" format=\"ascii\">-3 0\n 7 300</DataArray>",
                "1 2 0 1 0 0",
                "</VTKFile>",
            ),
        );
        let o = read_vti(&p, &Limits::default()).unwrap();
        assert_eq!(o.volume.data(), &expect);
        assert_eq!(o.volume.geometry().origin(), [1.5, 2.0, 3.0]);
        // binary, uncompressed, UInt64 header, header and data encoded separately
        let mut head = (raw.len() as u64).to_le_bytes().to_vec();
        let text = format!("{}{}", b64(&head), b64(&raw));
        let arr = format!(
            "<DataArray type=\"Int16\" Name=\"s\" format=\"binary\">\n {text}\n</DataArray>"
        );
        let p = write(
            "b.vti",
            &doc(
                "byte_order=\"LittleEndian\" header_type=\"UInt64\"",
                &arr,
                "0 1 0 1 0 0",
                "</VTKFile>",
            ),
        );
        assert_eq!(read_vti(&p, &Limits::default()).unwrap().volume.data(), &expect);
        // zlib blocks of 6 bytes (two blocks, the last partial), big-endian
        let be: Vec<u8> = values.iter().flat_map(|v| v.to_be_bytes()).collect();
        let blocks: Vec<Vec<u8>> = be
            .chunks(6)
            .map(|c| {
                let mut z =
                    flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
                z.write_all(c).unwrap();
                z.finish().unwrap()
            })
            .collect();
        head = [2u32, 6, 2, blocks[0].len() as u32, blocks[1].len() as u32]
            .iter()
            .flat_map(|v| v.to_be_bytes())
            .collect();
        let text = format!("{}{}", b64(&head), b64(&blocks.concat()));
        let arr =
            format!("<DataArray type=\"Int16\" Name=\"s\" format=\"binary\">{text}</DataArray>");
        let p = write(
            "z.vti",
            &doc(
                "byte_order=\"BigEndian\" compressor=\"vtkZLibDataCompressor\"",
                &arr,
                "0 1 0 1 0 0",
                "</VTKFile>",
            ),
        );
        assert_eq!(read_vti(&p, &Limits::default()).unwrap().volume.data(), &expect);
        // lz4, appended raw, one full block
        let block = lz4_flex::block::compress(&raw);
        let mut appended = [1u32, 8, 0, block.len() as u32]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect::<Vec<u8>>();
        appended.extend(&block);
        let arr = "<DataArray type=\"Int16\" Name=\"s\" format=\"appended\" offset=\"0\"/>";
        let mut file = doc(
            "byte_order=\"LittleEndian\" compressor=\"vtkLZ4DataCompressor\"",
            arr,
            "0 1 0 1 0 0",
            "<AppendedData encoding=\"raw\">\n _",
        );
        let doc_len = file.len();
        file.extend(&appended);
        file.extend(b"\n</AppendedData>\n</VTKFile>\n");
        let p = write("l.vti", &file);
        assert_eq!(read_vti(&p, &Limits::default()).unwrap().volume.data(), &expect);
        // the same file cut inside its block table and its data
        for cut in [doc_len + 5, doc_len + 17, file.len() - 30] {
            let p = write("cut.vti", &file[..cut]);
            assert!(read_vti(&p, &Limits::default()).is_err(), "cut at {cut}");
        }
    }

    #[test]
    fn two_pieces_fill_the_whole_extent() {
        let xml = "<VTKFile type=\"ImageData\"><ImageData WholeExtent=\"0 1 0 1 0 0\"><Piece Extent=\"0 1 0 0 0 0\"><PointData><DataArray type=\"UInt8\" format=\"ascii\">1 2</DataArray></PointData></Piece><Piece Extent=\"0 1 1 1 0 0\"><PointData><DataArray type=\"UInt8\" format=\"ascii\">3 4</DataArray></PointData></Piece></ImageData></VTKFile>";
        let p = write("p.vti", xml.as_bytes());
        assert_eq!(
            read_vti(&p, &Limits::default()).unwrap().volume.data(),
            &VoxelData::U8(vec![1, 2, 3, 4].into())
        );
        let p = write("r.vti", b"<VTKFile type=\"RectilinearGrid\"></VTKFile>");
        assert!(matches!(read_vti(&p, &Limits::default()), Err(IoError::UnsupportedField { .. })));
    }

    /// An empty `<PointData>` beside the values in `<CellData>` (pyvista's `channels.vti`)
    /// names the cell data, not a missing array.
    #[test]
    fn empty_point_data_beside_cell_data_names_the_cells() {
        let xml = "<VTKFile type=\"ImageData\"><ImageData WholeExtent=\"0 1 0 0 0 0\"><Piece Extent=\"0 1 0 0 0 0\"><PointData>\n</PointData><CellData Scalars=\"c\"><DataArray type=\"UInt8\" Name=\"c\" format=\"ascii\">1</DataArray></CellData></Piece></ImageData></VTKFile>";
        let p = write("cells.vti", xml.as_bytes());
        let err = read_vti(&p, &Limits::default()).unwrap_err().to_string();
        assert!(err.contains("CellData") && err.contains("only point data"), "{err}");
    }
}
