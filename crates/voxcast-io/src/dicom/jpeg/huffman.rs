//! Huffman tables (ITU-T T.81 Annex C), the entropy-coded bit stream (byte stuffing, fill
//! bytes, markers) and the decoding of one block's coefficients (F.2.2).

/// A decoding table built from a DHT's code counts and values.
#[derive(Debug)]
pub(super) struct Huffman {
    /// For the next 9 bits: (code length << 8) | value when a code of at most 9 bits starts
    /// them, 0 otherwise.
    fast: Vec<u16>,
    /// The largest code of each length 1..=16 (−1 when there is none).
    max_code: [i32; 17],
    /// The index in `values` of a code of each length, less the code.
    offset: [i32; 17],
    values: Vec<u8>,
}

const FAST_BITS: u32 = 9;

impl Huffman {
    /// The table with `counts[l − 1]` codes of length l and their `values`; refuses more
    /// than 256 values, values missing, and counts that overflow the code space (libjpeg's
    /// `JERR_BAD_HUFF_TABLE`: a code of all ones is reserved).
    pub(super) fn new(counts: &[u8; 16], values: &[u8]) -> Result<Huffman, String> {
        let total: usize = counts.iter().map(|c| *c as usize).sum();
        if total > 256 || total != values.len() {
            return Err(format!("a Huffman table of {total} codes (256 at most)"));
        }
        let mut table = Huffman {
            fast: vec![0; 1 << FAST_BITS],
            max_code: [-1; 17],
            offset: [0; 17],
            values: values.to_vec(),
        };
        let mut code = 0i32;
        let mut k = 0usize;
        for length in 1..=16u32 {
            let n = counts[length as usize - 1] as i32;
            table.offset[length as usize] = k as i32 - code;
            for _ in 0..n {
                if code >= (1 << length) - 1 {
                    return Err("a Huffman table whose code counts overflow their lengths".into());
                }
                if length <= FAST_BITS {
                    let spread = FAST_BITS - length;
                    let first = (code as usize) << spread;
                    let entry = (length as u16) << 8 | values[k] as u16;
                    table.fast[first..first + (1 << spread)].fill(entry);
                }
                code += 1;
                k += 1;
            }
            if n > 0 {
                table.max_code[length as usize] = code - 1;
            }
            code <<= 1;
        }
        Ok(table)
    }

    /// The next value in `bits`.
    fn decode(&self, bits: &mut Bits) -> Result<u8, String> {
        bits.ensure(16);
        let peek = bits.peek(16);
        let entry = self.fast[(peek >> (16 - FAST_BITS)) as usize];
        if entry != 0 {
            bits.consume((entry >> 8) as u32);
            return Ok(entry as u8);
        }
        for length in FAST_BITS + 1..=16 {
            let code = (peek >> (16 - length)) as i32;
            if code <= self.max_code[length as usize] {
                bits.consume(length);
                let at = (self.offset[length as usize] + code) as usize;
                return self.values.get(at).copied().ok_or_else(|| "a bad Huffman table".into());
            }
        }
        Err("a Huffman code that its table does not hold".into())
    }
}

/// The entropy-coded data of a scan, read MSB first: 0xFF 0x00 is a data byte 0xFF, fill
/// bytes 0xFF before a marker are skipped, and at a marker (or the end of the stream) zero
/// bits are supplied, counted so that a scan reading into them is reported as ending early.
pub(super) struct Bits<'a> {
    data: &'a [u8],
    /// The next byte of `data` to read.
    pos: usize,
    /// Buffered bits, the next at the top; `n` of them are valid.
    acc: u64,
    n: u32,
    /// A marker (or the end of the data) has been reached at `pos`.
    at_marker: bool,
    /// Bits taken from `data` and bits consumed since the scan (or the last restart) began.
    real: u64,
    used: u64,
}

impl<'a> Bits<'a> {
    pub(super) fn new(data: &'a [u8], pos: usize) -> Bits<'a> {
        Bits { data, pos, acc: 0, n: 0, at_marker: false, real: 0, used: 0 }
    }

    /// The next data byte, or `None` at a marker or the end (`pos` left on the marker).
    fn next_byte(&mut self) -> Option<u8> {
        let b = *self.data.get(self.pos)?;
        if b != 0xFF {
            self.pos += 1;
            return Some(b);
        }
        let mut p = self.pos + 1;
        while self.data.get(p) == Some(&0xFF) {
            p += 1;
        }
        if self.data.get(p) == Some(&0) {
            self.pos = p + 1;
            return Some(0xFF);
        }
        None
    }

    fn fill(&mut self) {
        while self.n <= 56 {
            let byte = if self.at_marker {
                0
            } else if let Some(b) = self.next_byte() {
                self.real += 8;
                b
            } else {
                self.at_marker = true;
                0
            };
            self.acc |= (byte as u64) << (56 - self.n);
            self.n += 8;
        }
    }

    fn ensure(&mut self, bits: u32) {
        if self.n < bits {
            self.fill();
        }
    }

    fn peek(&self, bits: u32) -> u32 {
        (self.acc >> (64 - bits)) as u32
    }

    fn consume(&mut self, bits: u32) {
        self.acc <<= bits;
        self.n -= bits;
        self.used += bits as u64;
    }

    /// The next `bits` (at most 16) bits as a number.
    fn receive(&mut self, bits: u32) -> u32 {
        if bits == 0 {
            return 0;
        }
        self.ensure(bits);
        let v = self.peek(bits);
        self.consume(bits);
        v
    }

    /// Whether more bits were consumed than the data held (the scan ended early).
    pub(super) fn overrun(&self) -> bool {
        self.used > self.real
    }

    /// Whether the data before the marker is spent: a code that does not decode there
    /// (from the 1-bit padding and the zero bits after it) is a scan that ends early.
    pub(super) fn exhausted(&self) -> bool {
        self.overrun() || (self.at_marker && self.real.saturating_sub(self.used) < 16)
    }

    /// At the end of an interval or a scan: only padding (fewer than 8 bits) may be left
    /// before the next marker. Returns the marker and the position after it (`None` at the
    /// end of the data), or why not.
    pub(super) fn end_of_interval(&self) -> Result<Option<(u8, usize)>, String> {
        let extra = "more entropy-coded data than the frame's blocks";
        if self.real.saturating_sub(self.used) >= 8 {
            return Err(extra.into());
        }
        let mut p = self.pos;
        if p >= self.data.len() {
            return Ok(None);
        }
        if self.data[p] != 0xFF {
            return Err(extra.into());
        }
        while self.data.get(p) == Some(&0xFF) {
            p += 1;
        }
        match self.data.get(p) {
            None => Ok(None),
            Some(0) => Err(extra.into()),
            Some(m) => Ok(Some((*m, p + 1))),
        }
    }

    /// The position of the marker that ends the scan (its first 0xFF).
    pub(super) fn position(&self) -> usize {
        self.pos
    }

    /// Starts the next restart interval at `pos` (just after its RSTn marker).
    pub(super) fn restart_at(&mut self, pos: usize) {
        *self = Bits::new(self.data, pos);
    }
}

/// The zigzag order: the natural (row-major) index of the k-th coefficient in the stream.
pub(super) const ZIGZAG: [usize; 64] = [
    0, 1, 8, 16, 9, 2, 3, 10, 17, 24, 32, 25, 18, 11, 4, 5, 12, 19, 26, 33, 40, 48, 41, 34, 27, 20,
    13, 6, 7, 14, 21, 28, 35, 42, 49, 56, 57, 50, 43, 36, 29, 22, 15, 23, 30, 37, 44, 51, 58, 59,
    52, 45, 38, 31, 39, 46, 53, 60, 61, 54, 47, 55, 62, 63,
];

/// `v`, the `bits` low bits of a coefficient, as the signed value it codes (F.2.2.1 EXTEND).
fn extend(v: u32, bits: u32) -> i32 {
    if bits == 0 {
        0
    } else if v < 1 << (bits - 1) {
        v as i32 - (1 << bits) + 1
    } else {
        v as i32
    }
}

/// Decodes one block's coefficients (natural order) with the DC predictor `predictor`.
/// Coefficients are kept as libjpeg keeps them, in 16 bits.
pub(super) fn decode_block(
    bits: &mut Bits,
    dc: &Huffman,
    ac: &Huffman,
    predictor: &mut i32,
    coefficients: &mut [i32; 64],
) -> Result<(), String> {
    coefficients.fill(0);
    let t = dc.decode(bits)? as u32;
    if t > 15 {
        return Err(format!("a DC difference of {t} bits (15 at most)"));
    }
    let diff = extend(bits.receive(t), t);
    *predictor = predictor.wrapping_add(diff);
    coefficients[0] = *predictor as i16 as i32;
    let mut k = 1usize;
    while k < 64 {
        let rs = ac.decode(bits)?;
        let (run, size) = ((rs >> 4) as usize, (rs & 15) as u32);
        if size == 0 {
            if run == 15 {
                k += 16;
                continue;
            }
            break;
        }
        k += run;
        if k > 63 {
            return Err("a run of AC coefficients past the end of its block".into());
        }
        coefficients[ZIGZAG[k]] = extend(bits.receive(size), size) as i16 as i32;
        k += 1;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_decode_and_unknown_codes_are_refused() {
        // Codes: 0 → 'a' (1 bit), 10 → 'b', 110 → 'c' (111 is not a code).
        let mut counts = [0u8; 16];
        counts[..3].copy_from_slice(&[1, 1, 1]);
        let t = Huffman::new(&counts, b"abc").unwrap();
        let data = [0b0101_1011, 0b0000_0000];
        let mut bits = Bits::new(&data, 0);
        let got: Vec<u8> = (0..4).map(|_| t.decode(&mut bits).unwrap()).collect();
        assert_eq!(got, b"abcc");
        let data = [0xFF, 0x00];
        let mut bits = Bits::new(&data, 0);
        assert!(t.decode(&mut bits).unwrap_err().contains("does not hold"));
        // A 12-bit code past the fast table.
        let mut counts = [0u8; 16];
        counts[0] = 1;
        counts[11] = 1;
        let t = Huffman::new(&counts, b"xy").unwrap();
        // 0 → x, 1000 0000 0000 → y (the first 12-bit code after 0 is 1 << 11).
        let data = [0b0100_0000, 0b0000_0000];
        let mut bits = Bits::new(&data, 0);
        assert_eq!(t.decode(&mut bits).unwrap(), b'x');
        assert_eq!(t.decode(&mut bits).unwrap(), b'y');
    }

    #[test]
    fn overfull_and_short_tables_are_refused() {
        let mut counts = [0u8; 16];
        counts[0] = 2; // two 1-bit codes: 0 and 1 (all ones is reserved)
        assert!(Huffman::new(&counts, b"ab").unwrap_err().contains("overflow"));
        counts[0] = 1;
        assert!(Huffman::new(&counts, b"").unwrap_err().contains("codes"));
        let counts = [17u8; 16];
        assert!(Huffman::new(&counts, &[0; 272]).unwrap_err().contains("272 codes"));
    }

    #[test]
    fn stuffing_fill_bytes_and_markers() {
        // FF 00 is a data byte; FF FF D9 is fill then EOI, where zero bits begin.
        let data = [0xFF, 0x00, 0x12, 0xFF, 0xFF, 0xD9];
        let mut bits = Bits::new(&data, 0);
        assert_eq!(bits.receive(16), 0xFF12);
        assert!(!bits.overrun());
        assert_eq!(bits.end_of_interval().unwrap(), Some((0xD9, 6)));
        assert_eq!(bits.position(), 3);
        assert_eq!(bits.receive(1), 0);
        assert!(bits.overrun());
        // A whole byte left before the marker is data the frame has no block for.
        let mut bits = Bits::new(&data, 0);
        bits.receive(8);
        assert!(bits.end_of_interval().unwrap_err().contains("more entropy-coded"));
    }

    #[test]
    fn extend_gives_signed_values() {
        assert_eq!(extend(0, 1), -1);
        assert_eq!(extend(1, 1), 1);
        assert_eq!(extend(0b010, 3), -5);
        assert_eq!(extend(0b110, 3), 6);
        assert_eq!(extend(0, 15), -32767);
    }
}
