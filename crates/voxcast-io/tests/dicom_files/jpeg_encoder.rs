//! A small JPEG encoder for the tests: sequential DCT (a float forward DCT, A.3.3 of
//! ITU-T T.81), Huffman coded with fixed tables (each DC category 0–15 in 5 bits; each AC
//! symbol in 8 bits, the rarest in 12), 8- or 12-bit precision, 1 to 4 components at full
//! resolution, interleaved or one scan each, with an optional restart interval. It makes
//! streams whose content is known for the decoder's tests; it does not aim at small files.

#![allow(dead_code)]

/// The zigzag order: the natural index of the k-th coefficient.
const ZIGZAG: [usize; 64] = [
    0, 1, 8, 16, 9, 2, 3, 10, 17, 24, 32, 25, 18, 11, 4, 5, 12, 19, 26, 33, 40, 48, 41, 34, 27, 20,
    13, 6, 7, 14, 21, 28, 35, 42, 49, 56, 57, 50, 43, 36, 29, 22, 15, 23, 30, 37, 44, 51, 58, 59,
    52, 45, 38, 31, 39, 46, 53, 60, 61, 54, 47, 55, 62, 63,
];

/// How to encode.
#[derive(Clone)]
pub struct JpegOptions {
    /// 8 or 12.
    pub precision: u8,
    /// The quantisation table (natural order), for every component.
    pub quant: [u16; 64],
    /// MCUs per restart interval (0: none).
    pub restart: u16,
    /// One scan of all components (else one scan each).
    pub interleaved: bool,
    /// DQT with 16-bit values (Pq = 1) even where 8 bits would do.
    pub wide_quant: bool,
    /// The sampling factors written for every component (they change nothing else here:
    /// all components are at full resolution).
    pub sampling: (u8, u8),
}

impl Default for JpegOptions {
    fn default() -> Self {
        JpegOptions {
            precision: 12,
            quant: [1; 64],
            restart: 0,
            interleaved: true,
            wide_quant: false,
            sampling: (1, 1),
        }
    }
}

/// The AC symbols in the order of their codes: EOB, ZRL, then by size and run.
fn ac_symbols() -> Vec<u8> {
    let mut v = vec![0x00, 0xF0];
    for s in 1..=15u8 {
        for r in 0..=15u8 {
            v.push(r << 4 | s);
        }
    }
    v
}

/// (code, length) of each symbol for the counts and values of a DHT.
fn codes(counts: &[u8; 16], values: &[u8]) -> [(u32, u32); 256] {
    let mut out = [(0, 0); 256];
    let (mut code, mut k) = (0u32, 0usize);
    for (l, n) in counts.iter().enumerate() {
        for _ in 0..*n {
            out[values[k] as usize] = (code, l as u32 + 1);
            code += 1;
            k += 1;
        }
        code <<= 1;
    }
    out
}

/// A DHT table: its code counts and values.
type Table = ([u8; 16], Vec<u8>);

/// The DC and AC tables.
fn tables() -> (Table, Table) {
    let mut dc = [0u8; 16];
    dc[4] = 16;
    let mut ac = [0u8; 16];
    ac[7] = 200;
    ac[11] = 42;
    ((dc, (0..16).collect()), (ac, ac_symbols()))
}

struct BitWriter {
    out: Vec<u8>,
    acc: u32,
    n: u32,
}

impl BitWriter {
    fn put(&mut self, value: u32, bits: u32) {
        for i in (0..bits).rev() {
            self.acc = self.acc << 1 | (value >> i & 1);
            self.n += 1;
            if self.n == 8 {
                self.byte();
            }
        }
    }

    fn byte(&mut self) {
        let b = self.acc as u8;
        self.out.push(b);
        if b == 0xFF {
            self.out.push(0);
        }
        self.acc = 0;
        self.n = 0;
    }

    /// Pads to a byte with 1 bits.
    fn flush(&mut self) {
        while self.n != 0 {
            self.put(1, 1);
        }
    }
}

/// The size category of `v` (bits of |v|) and its low bits as coded (F.1.2.1).
fn category(v: i32) -> (u32, u32) {
    let t = 32 - v.unsigned_abs().leading_zeros();
    let bits = if v < 0 { (v - 1) as u32 & ((1u32 << t) - 1) } else { v as u32 };
    (t, bits)
}

/// The quantised coefficients (natural order) of the block at (`bx`, `by`) of component
/// `c` (edges replicated).
fn block(
    samples: &[u16],
    (width, height, count): (usize, usize, usize),
    c: usize,
    (bx, by): (usize, usize),
    o: &JpegOptions,
) -> [i32; 64] {
    let shift = (1i32 << (o.precision - 1)) as f64;
    let s = |x: usize, y: usize| {
        let (x, y) = ((8 * bx + x).min(width - 1), (8 * by + y).min(height - 1));
        samples[(y * width + x) * count + c] as f64 - shift
    };
    let pi = std::f64::consts::PI;
    let cu = |u: usize| if u == 0 { std::f64::consts::FRAC_1_SQRT_2 } else { 1.0 };
    std::array::from_fn(|i| {
        let (u, v) = (i % 8, i / 8);
        let mut sum = 0.0;
        for y in 0..8 {
            for x in 0..8 {
                sum += s(x, y)
                    * (((2 * x + 1) * u) as f64 * pi / 16.0).cos()
                    * (((2 * y + 1) * v) as f64 * pi / 16.0).cos();
            }
        }
        (0.25 * cu(u) * cu(v) * sum / o.quant[i] as f64).round() as i32
    })
}

fn segment(out: &mut Vec<u8>, marker: u8, body: &[u8]) {
    out.extend_from_slice(&[0xFF, marker]);
    out.extend_from_slice(&(body.len() as u16 + 2).to_be_bytes());
    out.extend_from_slice(body);
}

/// Encodes `samples` (`width` × `height` pixels of `count` interleaved samples each).
pub fn encode_jpeg(
    samples: &[u16],
    width: usize,
    height: usize,
    count: usize,
    o: &JpegOptions,
) -> Vec<u8> {
    let mut out = vec![0xFF, 0xD8];
    // DQT (table 0).
    let mut dqt = vec![if o.wide_quant { 0x10 } else { 0x00 }];
    for k in ZIGZAG {
        if o.wide_quant {
            dqt.extend_from_slice(&o.quant[k].to_be_bytes());
        } else {
            dqt.push(o.quant[k] as u8);
        }
    }
    segment(&mut out, 0xDB, &dqt);
    // SOF0 for 8 bits, SOF1 for 12.
    let mut sof = vec![o.precision];
    sof.extend_from_slice(&(height as u16).to_be_bytes());
    sof.extend_from_slice(&(width as u16).to_be_bytes());
    sof.push(count as u8);
    for c in 0..count {
        sof.extend_from_slice(&[c as u8 + 1, o.sampling.0 << 4 | o.sampling.1, 0]);
    }
    segment(&mut out, if o.precision == 8 { 0xC0 } else { 0xC1 }, &sof);
    let ((dc_counts, dc_values), (ac_counts, ac_values)) = tables();
    let mut dht = vec![0x00];
    dht.extend_from_slice(&dc_counts);
    dht.extend_from_slice(&dc_values);
    dht.push(0x10);
    dht.extend_from_slice(&ac_counts);
    dht.extend_from_slice(&ac_values);
    segment(&mut out, 0xC4, &dht);
    if o.restart > 0 {
        segment(&mut out, 0xDD, &o.restart.to_be_bytes());
    }
    let (dc_codes, ac_codes) = (codes(&dc_counts, &dc_values), codes(&ac_counts, &ac_values));
    let scans: Vec<Vec<usize>> = if o.interleaved {
        vec![(0..count).collect()]
    } else {
        (0..count).map(|c| vec![c]).collect()
    };
    let (bw, bh) = (width.div_ceil(8), height.div_ceil(8));
    for scan in scans {
        let mut sos = vec![scan.len() as u8];
        for c in &scan {
            sos.extend_from_slice(&[*c as u8 + 1, 0x00]);
        }
        sos.extend_from_slice(&[0, 63, 0]);
        segment(&mut out, 0xDA, &sos);
        let mut w = BitWriter { out: Vec::new(), acc: 0, n: 0 };
        let mut predictors = [0i32; 4];
        for mcu in 0..bw * bh {
            if o.restart > 0 && mcu > 0 && mcu % o.restart as usize == 0 {
                w.flush();
                w.out.extend_from_slice(&[0xFF, 0xD0 + ((mcu / o.restart as usize - 1) % 8) as u8]);
                predictors = [0; 4];
            }
            for (s, c) in scan.iter().enumerate() {
                let q = block(samples, (width, height, count), *c, (mcu % bw, mcu / bw), o);
                let (t, bits) = category(q[0] - predictors[s]);
                predictors[s] = q[0];
                w.put(dc_codes[t as usize].0, dc_codes[t as usize].1);
                w.put(bits, t);
                let mut run = 0;
                for k in 1..64 {
                    let v = q[ZIGZAG[k]];
                    if v == 0 {
                        run += 1;
                        continue;
                    }
                    while run > 15 {
                        w.put(ac_codes[0xF0].0, ac_codes[0xF0].1);
                        run -= 16;
                    }
                    let (t, bits) = category(v);
                    let (code, len) = ac_codes[(run << 4 | t) as usize];
                    w.put(code, len);
                    w.put(bits, t);
                    run = 0;
                }
                if run > 0 {
                    w.put(ac_codes[0].0, ac_codes[0].1);
                }
            }
        }
        w.flush();
        out.extend_from_slice(&w.out);
    }
    out.extend_from_slice(&[0xFF, 0xD9]);
    out
}
