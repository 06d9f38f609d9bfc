//! One JPEG stream (one frame): its marker segments (SOI, SOF0/SOF1, DQT, DHT, DRI, SOS,
//! RSTn, EOI; APPn and COM skipped) and its scans, decoded block by block into the frame.

use super::huffman::{decode_block, Bits, Huffman, ZIGZAG};
use super::idct::idct_block;
use super::Fault;
use crate::dicom::FrameShape;

/// A component of the frame (from SOF).
struct Component {
    id: u8,
    h: u8,
    v: u8,
    /// Its quantisation table's number, and the table as it was at its scan.
    tq: u8,
    decoded: bool,
}

/// The frame header, checked against the DICOM attributes.
struct Frame {
    precision: u32,
    columns: usize,
    rows: usize,
    /// Bytes per sample in the output (Bits Allocated / 8).
    container: usize,
    components: Vec<Component>,
}

/// The tables in force: quantisation (natural order), Huffman DC and AC, restart interval.
#[derive(Default)]
struct Tables {
    quant: [Option<[u16; 64]>; 4],
    dc: [Option<Huffman>; 4],
    ac: [Option<Huffman>; 4],
    restart: u16,
}

/// The name of the process a SOFn (or hierarchical) marker starts, for those not decoded
/// here; `None` for SOF0/SOF1 and for markers that are not frame headers.
fn refused_process(marker: u8) -> Option<&'static str> {
    Some(match marker {
        0xC2 => "progressive DCT (SOF2)",
        0xC3 => "lossless (SOF3)",
        0xC5 => "hierarchical sequential DCT (SOF5)",
        0xC6 => "hierarchical progressive DCT (SOF6)",
        0xC7 => "hierarchical lossless (SOF7)",
        0xC9 => "arithmetic-coded sequential DCT (SOF9)",
        0xCA => "arithmetic-coded progressive DCT (SOF10)",
        0xCB => "arithmetic-coded lossless (SOF11)",
        0xCD => "hierarchical arithmetic-coded sequential DCT (SOF13)",
        0xCE => "hierarchical arithmetic-coded progressive DCT (SOF14)",
        0xCF => "hierarchical arithmetic-coded lossless (SOF15)",
        0xDE | 0xDF => "hierarchical (DHP/EXP)",
        0xF7 => "JPEG-LS (SOF55)",
        _ => return None,
    })
}

/// Reads marker segments from a JPEG stream.
struct Segments<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Segments<'a> {
    /// The next marker (fill bytes 0xFF before it skipped), or `None` at the end.
    fn marker(&mut self) -> Result<Option<u8>, Fault> {
        let Some(&b) = self.data.get(self.pos) else { return Ok(None) };
        if b != 0xFF {
            return Err(Fault::Bad(format!(
                "byte 0x{b:02X} at offset {} where a marker was expected",
                self.pos
            )));
        }
        while self.data.get(self.pos) == Some(&0xFF) {
            self.pos += 1;
        }
        let Some(&m) = self.data.get(self.pos) else { return Ok(None) };
        self.pos += 1;
        Ok(Some(m))
    }

    /// The body of the marker segment at `pos` (its length checked against the stream).
    fn segment(&mut self, marker: u8) -> Result<&'a [u8], Fault> {
        let left = self.data.len() - self.pos;
        if left < 2 {
            return Err(Fault::Bad(format!("the marker 0xFF{marker:02X} has no length")));
        }
        let len = u16::from_be_bytes([self.data[self.pos], self.data[self.pos + 1]]) as usize;
        if len < 2 || len > left {
            return Err(Fault::Bad(format!(
                "the 0xFF{marker:02X} segment's length {len} is past the {left} bytes left"
            )));
        }
        let body = &self.data[self.pos + 2..self.pos + len];
        self.pos += len;
        Ok(body)
    }
}

/// Decodes the JPEG stream `data` into `out`: `shape.rows` × `shape.columns` pixels of
/// `shape.samples` samples, little-endian in containers of `shape.bits_allocated` bits.
pub(super) fn decode_stream(data: &[u8], shape: &FrameShape, out: &mut [u8]) -> Result<(), Fault> {
    if data.get(..2) != Some(&[0xFF, 0xD8]) {
        return Err(Fault::Bad("the stream does not start with SOI (FF D8)".into()));
    }
    let mut segments = Segments { data, pos: 2 };
    let mut tables = Tables::default();
    let mut frame: Option<Frame> = None;
    while let Some(marker) = segments.marker()? {
        match marker {
            0xD9 => break,
            0xC0 | 0xC1 => {
                if frame.is_some() {
                    return Err(Fault::Bad("a second frame header (SOF)".into()));
                }
                frame = Some(frame_header(segments.segment(marker)?, shape)?);
            }
            0xC4 => huffman_tables(segments.segment(marker)?, &mut tables)?,
            0xDB => quant_tables(segments.segment(marker)?, &mut tables)?,
            0xDD => {
                let body = segments.segment(marker)?;
                let [a, b] = body else {
                    return Err(Fault::Bad(format!("a DRI segment of {} bytes", body.len())));
                };
                tables.restart = u16::from_be_bytes([*a, *b]);
            }
            0xDA => {
                let Some(frame) = frame.as_mut() else {
                    return Err(Fault::Bad("a scan (SOS) before the frame header".into()));
                };
                let header = segments.segment(marker)?;
                segments.pos = scan(header, data, segments.pos, frame, &tables, out)?;
            }
            0xE0..=0xEF | 0xFE | 0xCC => {
                segments.segment(marker)?;
            }
            0xD0..=0xD7 => {
                return Err(Fault::Bad(format!(
                    "RST{} after a scan's last MCU (more entropy-coded data than the frame's blocks)",
                    marker - 0xD0
                )));
            }
            0xDC => {
                return Err(Fault::Unsupported("a number of lines set by DNL".into()));
            }
            m => {
                if let Some(process) = refused_process(m) {
                    return Err(Fault::Unsupported(process.into()));
                }
                return Err(Fault::Bad(format!("an unexpected marker 0xFF{m:02X}")));
            }
        }
    }
    // The end: EOI, or the end of the stream (trailing padding and a missing EOI are
    // accepted once every component has been decoded).
    let Some(frame) = frame else {
        return Err(Fault::Bad("no frame header (SOF0 or SOF1)".into()));
    };
    if let Some(c) = frame.components.iter().find(|c| !c.decoded) {
        return Err(Fault::Bad(format!("component {} has no scan", c.id)));
    }
    Ok(())
}

/// SOF0/SOF1: checked against `shape` (rows, columns, samples, bits).
fn frame_header(body: &[u8], shape: &FrameShape) -> Result<Frame, Fault> {
    let bad = |why: String| Err(Fault::Bad(why));
    if body.len() < 6 {
        return bad(format!("a frame header of {} bytes", body.len()));
    }
    let precision = body[0] as u32;
    let rows = u16::from_be_bytes([body[1], body[2]]) as usize;
    let columns = u16::from_be_bytes([body[3], body[4]]) as usize;
    let count = body[5] as usize;
    if body.len() != 6 + 3 * count {
        return bad(format!("a frame header of {} bytes for {count} components", body.len()));
    }
    if precision != 8 && precision != 12 {
        return bad(format!("a sample precision of {precision} bits (8 or 12 for DCT)"));
    }
    if precision > shape.bits_allocated as u32 {
        return bad(format!(
            "{precision}-bit samples do not fit BitsAllocated {}",
            shape.bits_allocated
        ));
    }
    if rows == 0 {
        return Err(Fault::Unsupported("a number of lines set by DNL".into()));
    }
    if (columns, rows) != (shape.columns as usize, shape.rows as usize) {
        return bad(format!(
            "the frame header's {columns}x{rows} differs from Columns x Rows {}x{}",
            shape.columns, shape.rows
        ));
    }
    if count != shape.samples as usize {
        return bad(format!(
            "the frame header's {count} components differ from SamplesPerPixel {}",
            shape.samples
        ));
    }
    let mut components: Vec<Component> = Vec::with_capacity(count);
    for c in body[6..].chunks_exact(3) {
        let (id, h, v, tq) = (c[0], c[1] >> 4, c[1] & 15, c[2]);
        if !(1..=4).contains(&h) || !(1..=4).contains(&v) || tq > 3 {
            return bad(format!(
                "component {id}: sampling {h}x{v} and table {tq} (1 to 4, and 0 to 3)"
            ));
        }
        if components.iter().any(|o| o.id == id) {
            return bad(format!("two components numbered {id}"));
        }
        components.push(Component { id, h, v, tq, decoded: false });
    }
    if components.iter().any(|c| (c.h, c.v) != (components[0].h, components[0].v)) {
        return Err(Fault::Unsupported("subsampled components (4:2:2, 4:2:0, …)".into()));
    }
    let container = shape.bits_allocated as usize / 8;
    Ok(Frame { precision, columns, rows, container, components })
}

/// DHT: one or more tables.
fn huffman_tables(mut body: &[u8], tables: &mut Tables) -> Result<(), Fault> {
    while let Some((&tc_th, rest)) = body.split_first() {
        let (class, id) = (tc_th >> 4, (tc_th & 15) as usize);
        if class > 1 || id > 3 {
            return Err(Fault::Bad(format!("a Huffman table of class {class}, number {id}")));
        }
        let counts: [u8; 16] = rest
            .get(..16)
            .and_then(|c| c.try_into().ok())
            .ok_or_else(|| Fault::Bad("a DHT segment cut inside its code counts".into()))?;
        let total: usize = counts.iter().map(|c| *c as usize).sum();
        let values = rest
            .get(16..16 + total)
            .ok_or_else(|| Fault::Bad(format!("a DHT segment cut inside its {total} values")))?;
        let table = Huffman::new(&counts, values).map_err(Fault::Bad)?;
        if class == 0 {
            tables.dc[id] = Some(table);
        } else {
            tables.ac[id] = Some(table);
        }
        body = &rest[16 + total..];
    }
    Ok(())
}

/// DQT: one or more tables of 8-bit (Pq = 0) or 16-bit (Pq = 1) values, in zigzag order.
fn quant_tables(mut body: &[u8], tables: &mut Tables) -> Result<(), Fault> {
    while let Some((&pq_tq, rest)) = body.split_first() {
        let (pq, id) = (pq_tq >> 4, (pq_tq & 15) as usize);
        if pq > 1 || id > 3 {
            return Err(Fault::Bad(format!("a quantisation table of precision {pq}, number {id}")));
        }
        let size = 64 * (pq as usize + 1);
        let values = rest
            .get(..size)
            .ok_or_else(|| Fault::Bad("a DQT segment cut inside its table".into()))?;
        let mut table = [0u16; 64];
        for (k, natural) in ZIGZAG.iter().enumerate() {
            table[*natural] = if pq == 0 {
                values[k] as u16
            } else {
                u16::from_be_bytes([values[2 * k], values[2 * k + 1]])
            };
        }
        tables.quant[id] = Some(table);
        body = &rest[size..];
    }
    Ok(())
}

/// A component of the scan with the tables it uses.
struct ScanComponent<'t> {
    /// Its index in the frame (the sample of the pixel it fills).
    index: usize,
    h: usize,
    v: usize,
    quant: &'t [u16; 64],
    dc: &'t Huffman,
    ac: &'t Huffman,
}

/// One scan (SOS `header`, its entropy-coded data from `start`), decoded into `out`.
/// Returns the position of the marker after it. The spectral selection and approximation
/// bytes are not checked (0, 63, 0 in sequential DCT): as libjpeg, which only warns, a scan
/// that leaves them zero is decoded (pydicom's `JPEG-lossy.dcm`).
fn scan(
    header: &[u8],
    data: &[u8],
    start: usize,
    frame: &mut Frame,
    tables: &Tables,
    out: &mut [u8],
) -> Result<usize, Fault> {
    let bad = |why: String| Fault::Bad(why);
    let count = *header.first().unwrap_or(&0) as usize;
    if count == 0 || count > 4 || header.len() != 4 + 2 * count {
        return Err(bad(format!("a scan header of {} bytes for {count} components", header.len())));
    }
    let mut components: Vec<ScanComponent> = Vec::with_capacity(count);
    for c in header[1..1 + 2 * count].chunks_exact(2) {
        let (id, td, ta) = (c[0], (c[1] >> 4) as usize, (c[1] & 15) as usize);
        let index = frame
            .components
            .iter()
            .position(|f| f.id == id)
            .ok_or_else(|| bad(format!("the scan names component {id}, not in the frame")))?;
        let f = &mut frame.components[index];
        if f.decoded {
            return Err(bad(format!("component {id} is in two scans")));
        }
        f.decoded = true;
        let missing = |what: &str, n: usize| {
            bad(format!("component {id} uses {what} table {n}, which no marker defined"))
        };
        let quant = tables.quant[f.tq as usize]
            .as_ref()
            .ok_or_else(|| missing("quantisation", f.tq as usize))?;
        let dc =
            tables.dc.get(td).and_then(Option::as_ref).ok_or_else(|| missing("DC Huffman", td))?;
        let ac =
            tables.ac.get(ta).and_then(Option::as_ref).ok_or_else(|| missing("AC Huffman", ta))?;
        components.push(ScanComponent { index, h: f.h as usize, v: f.v as usize, quant, dc, ac });
    }
    // The MCU: one block of a lone component; H × V blocks of each component when
    // interleaved (A.2.3), at most 10.
    let (h_max, v_max) = (
        frame.components.iter().map(|c| c.h as usize).max().unwrap_or(1),
        frame.components.iter().map(|c| c.v as usize).max().unwrap_or(1),
    );
    let (mcus_x, mcus_y) = if count == 1 {
        // Every component is at full resolution (subsampling is refused).
        (frame.columns.div_ceil(8), frame.rows.div_ceil(8))
    } else {
        if components.iter().map(|c| c.h * c.v).sum::<usize>() > 10 {
            return Err(bad("an MCU of more than 10 blocks".into()));
        }
        (frame.columns.div_ceil(8 * h_max), frame.rows.div_ceil(8 * v_max))
    };
    let total = mcus_x * mcus_y;
    let restart = tables.restart as usize;
    let mut bits = Bits::new(data, start);
    let mut predictors = [0i32; 4];
    let mut coefficients = [0i32; 64];
    for mcu in 0..total {
        if restart > 0 && mcu > 0 && mcu % restart == 0 {
            // RSTn: the interval ends on a byte boundary; predictors start again at 0.
            let want = 0xD0 + ((mcu / restart - 1) % 8) as u8;
            match bits.end_of_interval().map_err(bad)? {
                Some((m, after)) if m == want => bits.restart_at(after),
                found => {
                    return Err(bad(format!(
                        "RST{} expected after MCU {mcu} of {total}, found {}",
                        want - 0xD0,
                        found.map_or("the end of the data".into(), |(m, _)| format!("0xFF{m:02X}"))
                    )))
                }
            }
            predictors = [0; 4];
        }
        let (mx, my) = (mcu % mcus_x, mcu / mcus_x);
        for (s, c) in components.iter().enumerate() {
            let (h, v) = if count == 1 { (1, 1) } else { (c.h, c.v) };
            for by in 0..v {
                for bx in 0..h {
                    decode_block(&mut bits, c.dc, c.ac, &mut predictors[s], &mut coefficients)
                        .map_err(|why| {
                            if bits.exhausted() {
                                bad(format!("the scan's data ends inside MCU {mcu} of {total}"))
                            } else {
                                bad(format!("MCU {mcu} of {total}: {why}"))
                            }
                        })?;
                    let block = idct_block(&coefficients, c.quant, frame.precision);
                    let (x0, y0) = (8 * (mx * h + bx), 8 * (my * v + by));
                    put_block(&block, x0, y0, c.index, frame, out);
                }
            }
        }
        if bits.overrun() {
            return Err(bad(format!("the scan's data ends inside MCU {mcu} of {total}")));
        }
    }
    bits.end_of_interval().map_err(|why| bad(format!("after the {total} MCUs: {why}")))?;
    Ok(bits.position())
}

/// Writes the samples of a block at (`x0`, `y0`) into `out` as sample `index` of each pixel
/// (the part inside the frame), in the first two bytes of its container.
fn put_block(block: &[u16; 64], x0: usize, y0: usize, index: usize, frame: &Frame, out: &mut [u8]) {
    let (samples, container) = (frame.components.len(), frame.container);
    for y in y0..(y0 + 8).min(frame.rows) {
        for x in x0..(x0 + 8).min(frame.columns) {
            let v = block[8 * (y - y0) + (x - x0)];
            let at = ((y * frame.columns + x) * samples + index) * container;
            if container == 1 {
                out[at] = v as u8;
            } else {
                out[at..at + 2].copy_from_slice(&v.to_le_bytes());
            }
        }
    }
}
