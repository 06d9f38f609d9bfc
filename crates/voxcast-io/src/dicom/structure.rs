//! The element structure of a DICOM Part 10 file checked before dicom-rs reads it.
//!
//! dicom-rs reserves each element's value at the length its header declares, so one damaged
//! length can make it allocate gigabytes for a file of a few hundred bytes. This walk reads
//! only the element headers (tag, VR, length; values are skipped by seeking) of the file meta
//! group and the data set — sequences and their items, nested to any depth up to
//! [`MAX_DEPTH`], and encapsulated pixel data fragment by fragment — and refuses a file in
//! which any defined length runs past the end of what contains it (its item, its sequence,
//! the file), or which ends inside an element header: the length of every value dicom-rs
//! will read is then bounded by the file's size.
//!
//! It follows PS3.5 §7: explicit VR (2-byte lengths, or 2 reserved bytes and a 4-byte length
//! for OB, OD, OF, OL, OV, OW, SQ, SV, UC, UN, UR, UT and UV), implicit VR (4-byte lengths;
//! sequences known from the standard dictionary), little or big endian by the transfer
//! syntax; an undefined length (FFFFFFFFH) only where the standard allows one (SQ, UN, and
//! the encapsulated pixel data) and for any element in implicit VR. An undefined-length UN
//! in explicit VR (§6.2.2: a sequence in implicit VR) is refused: dicom-rs 0.10 reads it as
//! one value of 4 GiB (pydicom's `UN_sequence.dcm`: 3.6 GB for 674 bytes). An unknown VR in explicit VR
//! is refused too (a damaged file, or an implicit VR data set under an explicit transfer
//! syntax, which dicom-rs misreads: `SC_rgb_jpeg.dcm`, 1.2 GB). A deflated data set is not
//! walked (its lengths bound the inflated stream, not the file). A binary value whose length
//! is not a whole number of its VR's values (a UL of 2 bytes) is refused: dicom-rs loses its
//! place in the file after one (fuzzing found a 654-byte file that took 4 GB).

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

use dicom_core::dictionary::{DataDictionary, DataDictionaryEntry, VirtualVr};
use dicom_core::{Tag, VR};
use dicom_dictionary_std::StandardDataDictionary;

use crate::IoError;

/// The deepest nesting of sequences walked (and read): deeper is refused.
pub const MAX_DEPTH: usize = 32;

const UNDEFINED: u32 = 0xFFFF_FFFF;
const ITEM: (u16, u16) = (0xFFFE, 0xE000);
const ITEM_END: (u16, u16) = (0xFFFE, 0xE00D);
const SEQUENCE_END: (u16, u16) = (0xFFFE, 0xE0DD);
const PIXEL_DATA: (u16, u16) = (0x7FE0, 0x0010);

/// How the data set is encoded.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Encoding {
    explicit: bool,
    big_endian: bool,
}

/// An element header: tag (group, element), VR and length.
type Header = ((u16, u16), VR, u32);

struct Walker<'p> {
    path: &'p Path,
    reader: BufReader<File>,
    pos: u64,
    /// True once the top-level Pixel Data element's header has been read.
    pixel_data: bool,
}

/// Checks the element structure of the Part 10 file `path` (see the module notes).
pub(crate) fn check_structure(path: &Path) -> Result<(), IoError> {
    check_structure_reporting(path).map_err(|d| d.error)
}

/// Damage found by [`check_structure_reporting`].
pub(crate) struct Damage {
    /// What is wrong, and where.
    pub error: IoError,
    /// True when it lies in or after the top-level Pixel Data element: every element before
    /// it was checked and is sound, so the attributes before the pixel data can be read.
    pub after_header: bool,
}

/// [`check_structure`], saying on damage whether the attributes before the pixel data are
/// sound (a file cut inside its pixel data, as pydicom-data's
/// `emri_small_jpeg_2k_lossless_too_short.dcm`).
pub(crate) fn check_structure_reporting(path: &Path) -> Result<(), Damage> {
    let early = |error| Damage { error, after_header: false };
    let file = File::open(path).map_err(|e| early(IoError::os(path, e)))?;
    let len = file.metadata().map_err(|e| early(IoError::os(path, e)))?.len();
    let mut w = Walker { path, reader: BufReader::new(file), pos: 0, pixel_data: false };
    walk(&mut w, len).map_err(|error| Damage { error, after_header: w.pixel_data })
}

/// The walk of [`check_structure`] over a file of `len` bytes.
fn walk(w: &mut Walker, len: u64) -> Result<(), IoError> {
    if len < 132 {
        return Err(w.truncated("the preamble"));
    }
    w.skip(132)?;
    // The file meta group: explicit VR little endian, group 0002 only.
    let meta = Encoding { explicit: true, big_endian: false };
    let mut syntax = String::new();
    // The group length, and where the elements it counts begin: dicom-rs reads the meta
    // group by it, so its elements must end exactly there (or the data set is read from
    // the wrong byte, and its lengths are garbage).
    let mut group: Option<(u64, u64)> = None;
    loop {
        if w.pos + 4 > len {
            return Err(w.truncated("the file meta group"));
        }
        let mut tag = [0u8; 2];
        w.peek_exact(&mut tag)?;
        if u16::from_le_bytes(tag) != 0x0002 {
            break;
        }
        let (t, vr, length) = w.header(meta, len)?;
        if length == UNDEFINED {
            return Err(w.bad(t, "has an undefined length in the file meta group"));
        }
        w.fits(t, length, len)?;
        if t == (0x0002, 0x0000) && vr == VR::UL && length == 4 && group.is_none() {
            let mut value = [0u8; 4];
            w.read_exact(&mut value, "the file meta group length")?;
            group = Some((u32::from_le_bytes(value) as u64, w.pos));
        } else if t == (0x0002, 0x0010) && vr == VR::UI && length <= 64 {
            let mut value = vec![0u8; length as usize];
            w.read_exact(&mut value, "the transfer syntax")?;
            syntax = String::from_utf8_lossy(&value).trim_matches(['\0', ' ']).to_string();
        } else {
            w.skip(length as u64)?;
        }
    }
    if let Some((stated, start)) = group {
        let found = w.pos - start;
        if found != stated {
            return Err(w.bad(
                (0x0002, 0x0000),
                &format!("(File Meta Information Group Length) says {stated} bytes, but the group's elements take {found}: the meta group is damaged"),
            ));
        }
    }
    let encoding = match syntax.as_str() {
        "1.2.840.10008.1.2" => Encoding { explicit: false, big_endian: false },
        "1.2.840.10008.1.2.2" => Encoding { explicit: true, big_endian: true },
        // Deflated: the lengths bound the inflated stream (dicom-rs inflates it).
        "1.2.840.10008.1.2.1.99" => return Ok(()),
        _ => Encoding { explicit: true, big_endian: false },
    };
    w.data_set(encoding, len, 0, false)
}

impl Walker<'_> {
    fn truncated(&self, inside: &str) -> IoError {
        IoError::data(
            self.path,
            "DICOM",
            format!("the file ends inside {inside} at byte {} (truncated)", self.pos),
        )
    }

    fn bad(&self, (g, e): (u16, u16), what: &str) -> IoError {
        IoError::data(self.path, "DICOM", format!("element ({g:04X},{e:04X}) {what}"))
    }

    fn read_exact(&mut self, buf: &mut [u8], inside: &str) -> Result<(), IoError> {
        match self.reader.read_exact(buf) {
            Ok(()) => {
                self.pos += buf.len() as u64;
                Ok(())
            }
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => Err(self.truncated(inside)),
            Err(e) => Err(IoError::os(self.path, e)),
        }
    }

    fn peek_exact(&mut self, buf: &mut [u8]) -> Result<(), IoError> {
        self.read_exact(buf, "an element header")?;
        self.reader.seek_relative(-(buf.len() as i64)).map_err(|e| IoError::os(self.path, e))?;
        self.pos -= buf.len() as u64;
        Ok(())
    }

    fn skip(&mut self, n: u64) -> Result<(), IoError> {
        self.reader.seek_relative(n as i64).map_err(|e| IoError::os(self.path, e))?;
        self.pos += n;
        Ok(())
    }

    /// Refuses a defined `length` that runs past `end`.
    fn fits(&self, tag: (u16, u16), length: u32, end: u64) -> Result<(), IoError> {
        let left = end.saturating_sub(self.pos);
        if length != UNDEFINED && length as u64 > left {
            return Err(self.bad(
                tag,
                &format!(
                    "declares {length} bytes at byte {}, but only {left} remain in what holds it (a damaged length, or a truncated file)",
                    self.pos
                ),
            ));
        }
        Ok(())
    }

    /// One element header: its tag, its VR (`UN` for item tags and for implicit VR) and its
    /// length. An unknown VR in explicit VR is refused.
    fn header(&mut self, enc: Encoding, end: u64) -> Result<Header, IoError> {
        if self.pos + 8 > end {
            return Err(self.truncated("an element header"));
        }
        let mut h = [0u8; 8];
        self.read_exact(&mut h, "an element header")?;
        let u16_at = |i: usize| {
            let b = [h[i], h[i + 1]];
            if enc.big_endian {
                u16::from_be_bytes(b)
            } else {
                u16::from_le_bytes(b)
            }
        };
        let u32_of =
            |b: [u8; 4]| if enc.big_endian { u32::from_be_bytes(b) } else { u32::from_le_bytes(b) };
        let tag = (u16_at(0), u16_at(2));
        if tag.0 == 0xFFFE || !enc.explicit {
            return Ok((tag, VR::UN, u32_of([h[4], h[5], h[6], h[7]])));
        }
        let Some(vr) = VR::from_binary([h[4], h[5]]) else {
            return Err(self.bad(
                tag,
                &format!(
                    "has no value representation (bytes {:02X} {:02X}) in an explicit VR data set: the file is damaged, or its data set is implicit VR although its transfer syntax says explicit",
                    h[4], h[5]
                ),
            ));
        };
        let long = matches!(
            vr,
            VR::OB
                | VR::OD
                | VR::OF
                | VR::OL
                | VR::OV
                | VR::OW
                | VR::SQ
                | VR::SV
                | VR::UC
                | VR::UN
                | VR::UR
                | VR::UT
                | VR::UV
        );
        if !long {
            return Ok((tag, vr, u16_at(6) as u32));
        }
        if self.pos + 4 > end {
            return Err(self.truncated("an element header"));
        }
        let mut l = [0u8; 4];
        self.read_exact(&mut l, "an element header")?;
        Ok((tag, vr, u32_of(l)))
    }

    /// The elements up to `end` (or, `delimited`, up to an item delimiter).
    fn data_set(
        &mut self,
        enc: Encoding,
        end: u64,
        depth: usize,
        delimited: bool,
    ) -> Result<(), IoError> {
        loop {
            if self.pos >= end {
                if delimited {
                    return Err(self.truncated("an item of undefined length"));
                }
                return Ok(());
            }
            let (tag, vr, length) = self.header(enc, end)?;
            if depth == 0 && tag == PIXEL_DATA {
                self.pixel_data = true;
            }
            if tag == ITEM_END && delimited {
                return Ok(());
            }
            if tag.0 == 0xFFFE {
                return Err(self.bad(tag, "(an item or delimiter) stands among the elements"));
            }
            // The VR the value is read by: the header's, or in implicit VR the dictionary's.
            let known = if enc.explicit {
                Some(vr)
            } else {
                match StandardDataDictionary.by_tag(Tag(tag.0, tag.1)).map(|e| e.vr()) {
                    Some(VirtualVr::Exact(vr)) => Some(vr),
                    _ => None,
                }
            };
            let sequence = known == Some(VR::SQ);
            let size = match known {
                Some(VR::US | VR::SS) => 2,
                Some(VR::UL | VR::SL | VR::FL | VR::AT) => 4,
                Some(VR::FD | VR::SV | VR::UV) => 8,
                _ => 1,
            };
            if length != UNDEFINED && length % size != 0 {
                // dicom-rs misreads the rest of the file after such a value (pydicom refuses
                // it too): found by fuzzing, a (0000,0000) UL of 2 bytes made it take 4 GB.
                return Err(self.bad(
                    tag,
                    &format!(
                        "of VR {:?} holds {length} bytes, not a whole number of {size}-byte values",
                        known.unwrap_or(vr)
                    ),
                ));
            }
            if length == UNDEFINED {
                let inner = match vr {
                    // §6.2.2: an undefined-length UN holds implicit VR little endian items,
                    // but dicom-rs 0.10 reads it as a value of 4 GiB: refused.
                    VR::UN if enc.explicit => {
                        return Err(self.bad(
                            tag,
                            "is an unknown sequence (VR UN of undefined length), which the DICOM library reads as a 4 GiB value: not read",
                        ))
                    }
                    VR::SQ | VR::UN => enc,
                    VR::OB | VR::OW if tag == PIXEL_DATA => {
                        self.fragments(enc, end)?;
                        continue;
                    }
                    _ => {
                        return Err(self.bad(tag, &format!("of VR {vr:?} has an undefined length")))
                    }
                };
                self.items(inner, None, end, depth + 1)?;
                continue;
            }
            self.fits(tag, length, end)?;
            if sequence {
                let stop = self.pos + length as u64;
                self.items(enc, Some(stop), stop, depth + 1)?;
                if self.pos != stop {
                    self.skip(stop - self.pos)?;
                }
            } else {
                self.skip(length as u64)?;
            }
        }
    }

    /// A sequence's items: up to `stop` (a defined length) or its delimiter.
    fn items(
        &mut self,
        enc: Encoding,
        stop: Option<u64>,
        end: u64,
        depth: usize,
    ) -> Result<(), IoError> {
        if depth > MAX_DEPTH {
            return Err(IoError::data(
                self.path,
                "DICOM",
                format!("sequences are nested deeper than {MAX_DEPTH} at byte {}", self.pos),
            ));
        }
        loop {
            if stop.is_some_and(|s| self.pos >= s) {
                return Ok(());
            }
            let (tag, _, length) = self.header(enc, end)?;
            match tag {
                SEQUENCE_END if stop.is_none() => return Ok(()),
                ITEM if length == UNDEFINED => {
                    self.data_set(enc, end, depth, true)?;
                }
                ITEM => {
                    self.fits(tag, length, end)?;
                    let item_end = self.pos + length as u64;
                    self.data_set(enc, item_end, depth, false)?;
                }
                _ => return Err(self.bad(tag, "stands where a sequence item should")),
            }
        }
    }

    /// Encapsulated pixel data: the offset table and the fragments, up to the delimiter.
    fn fragments(&mut self, enc: Encoding, end: u64) -> Result<(), IoError> {
        loop {
            let (tag, _, length) = self.header(Encoding { explicit: false, ..enc }, end)?;
            match tag {
                SEQUENCE_END => return Ok(()),
                ITEM if length != UNDEFINED => {
                    self.fits(tag, length, end)?;
                    self.skip(length as u64)?;
                }
                _ => return Err(self.bad(tag, "stands where a pixel data fragment should")),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Part 10 file: preamble, a meta group naming `syntax`, then `body`.
    fn part10(syntax: &str, body: &[u8]) -> Vec<u8> {
        let mut out = vec![0u8; 128];
        out.extend_from_slice(b"DICM");
        let mut uid = syntax.as_bytes().to_vec();
        if uid.len() % 2 == 1 {
            uid.push(0);
        }
        out.extend_from_slice(&[0x02, 0x00, 0x10, 0x00, b'U', b'I']);
        out.extend_from_slice(&(uid.len() as u16).to_le_bytes());
        out.extend_from_slice(&uid);
        out.extend_from_slice(body);
        out
    }

    fn explicit(tag: (u16, u16), vr: &[u8; 2], value: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(&tag.0.to_le_bytes());
        out.extend_from_slice(&tag.1.to_le_bytes());
        out.extend_from_slice(vr);
        out.extend_from_slice(&(value.len() as u16).to_le_bytes());
        out.extend_from_slice(value);
        out
    }

    /// Found by fuzzing (fuzz/regressions/dicom/meta-group-length-mismatch.dcm): a meta
    /// group whose stated length runs past its elements into the data set; dicom-rs read
    /// the data set from that byte, and a garbage UL length took 3 GB.
    #[test]
    fn a_meta_group_length_that_disagrees_with_its_elements_is_refused() {
        let uid = explicit((0x0002, 0x0010), b"UI", b"1.2.840.10008.1.2\0");
        for (stated, ok) in [(uid.len() as u32, true), (uid.len() as u32 + 8, false)] {
            let mut bytes = vec![0u8; 128];
            bytes.extend_from_slice(b"DICM");
            bytes.extend_from_slice(&explicit((0x0002, 0x0000), b"UL", &stated.to_le_bytes()));
            bytes.extend_from_slice(&uid);
            // Implicit VR little endian: tag, 4-byte length.
            bytes.extend_from_slice(&[0x08, 0x00, 0x60, 0x00, 2, 0, 0, 0, b'C', b'T']);
            let result = check("group-length.dcm", &bytes);
            if ok {
                result.unwrap();
            } else {
                let err = result.unwrap_err().to_string();
                assert!(err.contains("Group Length") && err.contains("damaged"), "{err}");
            }
        }
    }

    fn check(name: &str, bytes: &[u8]) -> Result<(), IoError> {
        let dir =
            std::env::temp_dir().join(format!("voxcast-dcm-structure-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        check_structure(&path)
    }

    #[test]
    fn lengths_past_the_end_are_refused() {
        let rows = explicit((0x0028, 0x0010), b"US", &4u16.to_le_bytes());
        let good = part10("1.2.840.10008.1.2.1", &rows);
        check("good.dcm", &good).unwrap();
        // Pixel data (OW) declaring 4 GiB − 2 in a file of a few hundred bytes.
        let mut body = rows.clone();
        body.extend_from_slice(&[0xE0, 0x7F, 0x10, 0x00, b'O', b'W', 0, 0]);
        body.extend_from_slice(&0xFFFF_FFFEu32.to_le_bytes());
        body.extend_from_slice(&[0u8; 8]);
        let err = check("long.dcm", &part10("1.2.840.10008.1.2.1", &body)).unwrap_err();
        assert!(err.to_string().contains("(7FE0,0010) declares 4294967294 bytes"), "{err}");
        // Cut inside a header.
        let err = check("cut.dcm", &good[..good.len() - 3]).unwrap_err();
        assert!(err.to_string().contains("truncated"), "{err}");
    }

    #[test]
    fn nested_items_are_checked_in_implicit_vr() {
        // Implicit VR: (0008,1140) is a sequence in the dictionary; its item's element lies.
        let mut item = Vec::new();
        item.extend_from_slice(&[0x08, 0x00, 0x50, 0x11]);
        item.extend_from_slice(&1000u32.to_le_bytes());
        item.extend_from_slice(b"1.2");
        let mut seq = Vec::new();
        seq.extend_from_slice(&[0xFE, 0xFF, 0x00, 0xE0]);
        seq.extend_from_slice(&(item.len() as u32).to_le_bytes());
        seq.extend_from_slice(&item);
        let mut body = vec![0x08, 0x00, 0x40, 0x11];
        body.extend_from_slice(&(seq.len() as u32).to_le_bytes());
        body.extend_from_slice(&seq);
        body.extend_from_slice(&[0x28, 0x00, 0x10, 0x00, 2, 0, 0, 0, 4, 0]);
        let err = check("nested.dcm", &part10("1.2.840.10008.1.2", &body)).unwrap_err();
        assert!(err.to_string().contains("(0008,1150) declares 1000 bytes"), "{err}");
    }

    /// Found by fuzzing (fuzz/regressions/dicom/ul-of-2-bytes.dcm): a group length (UL) of
    /// 2 bytes, after which dicom-rs lost its place and took 4 GB.
    #[test]
    fn binary_values_of_a_wrong_length_are_refused() {
        let mut body = vec![0x00, 0x00, 0x00, 0x00, 2, 0, 0, 0, b'M', b'R'];
        body.extend_from_slice(&[0x28, 0x00, 0x10, 0x00, 2, 0, 0, 0, 4, 0]);
        let err = check("ul.dcm", &part10("1.2.840.10008.1.2", &body)).unwrap_err();
        assert!(err.to_string().contains("(0000,0000) of VR UL holds 2 bytes"), "{err}");
    }

    #[test]
    fn deep_nesting_is_refused() {
        // Explicit VR: SQ of undefined length, item of undefined length, 40 deep.
        let mut body = Vec::new();
        for _ in 0..40 {
            body.extend_from_slice(&[
                0x08, 0x00, 0x40, 0x11, b'S', b'Q', 0, 0, 0xFF, 0xFF, 0xFF, 0xFF,
            ]);
            body.extend_from_slice(&[0xFE, 0xFF, 0x00, 0xE0, 0xFF, 0xFF, 0xFF, 0xFF]);
        }
        let err = check("deep.dcm", &part10("1.2.840.10008.1.2.1", &body)).unwrap_err();
        assert!(err.to_string().contains("nested deeper"), "{err}");
    }
}
