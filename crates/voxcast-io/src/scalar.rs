//! The scalar types files store, and their conversion to voxcast's native voxel types.
//!
//! Formats store more types than voxcast keeps (u8, u16, i16, f32). [`decode_scalars`] keeps
//! those four as they are and converts the others, by this rule:
//!
//! | stored | becomes |
//! |---|---|
//! | u8, u16, i16, f32 | the same type |
//! | i8, i32, u32, i64, u64 | the smallest native integer type that holds **every value of the file exactly**: u8 if all are in 0..=255, else i16 (signed stored types) or u16 (unsigned) if all fit, else the other 16-bit type if all fit, else f32 (exact up to 2²⁴ in magnitude, rounded to nearest beyond) |
//! | f64 | f32 (rounded to nearest; values beyond f32's range become ±∞) |
//!
//! So an int32 CT in Hounsfield units becomes i16, an int8 label map u8 or i16, and only data
//! that no native integer type holds becomes float.

use voxcast::volume::VoxelData;

use crate::raw::Endian;

/// A scalar type as a file stores it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ScalarType {
    /// Signed 8-bit.
    I8,
    /// Unsigned 8-bit.
    U8,
    /// Signed 16-bit.
    I16,
    /// Unsigned 16-bit.
    U16,
    /// Signed 32-bit.
    I32,
    /// Unsigned 32-bit.
    U32,
    /// Signed 64-bit.
    I64,
    /// Unsigned 64-bit.
    U64,
    /// 32-bit IEEE float.
    F32,
    /// 64-bit IEEE float.
    F64,
}

impl ScalarType {
    /// The voxel type that keeps this type as stored (u8, u16, i16, f32); `None` for the
    /// types [`decode_scalars`] converts.
    pub fn native(self) -> Option<voxcast::VoxelType> {
        match self {
            ScalarType::U8 => Some(voxcast::VoxelType::U8),
            ScalarType::U16 => Some(voxcast::VoxelType::U16),
            ScalarType::I16 => Some(voxcast::VoxelType::I16),
            ScalarType::F32 => Some(voxcast::VoxelType::F32),
            _ => None,
        }
    }

    /// Bytes one value takes.
    pub fn size_bytes(self) -> usize {
        match self {
            ScalarType::I8 | ScalarType::U8 => 1,
            ScalarType::I16 | ScalarType::U16 => 2,
            ScalarType::I32 | ScalarType::U32 | ScalarType::F32 => 4,
            ScalarType::I64 | ScalarType::U64 | ScalarType::F64 => 8,
        }
    }

    /// True for the float types.
    pub fn is_float(self) -> bool {
        matches!(self, ScalarType::F32 | ScalarType::F64)
    }

    /// True for the signed integer types.
    pub fn is_signed_integer(self) -> bool {
        matches!(self, ScalarType::I8 | ScalarType::I16 | ScalarType::I32 | ScalarType::I64)
    }

    /// A short name (`int32`, `float64`, …).
    pub fn name(self) -> &'static str {
        match self {
            ScalarType::I8 => "int8",
            ScalarType::U8 => "uint8",
            ScalarType::I16 => "int16",
            ScalarType::U16 => "uint16",
            ScalarType::I32 => "int32",
            ScalarType::U32 => "uint32",
            ScalarType::I64 => "int64",
            ScalarType::U64 => "uint64",
            ScalarType::F32 => "float32",
            ScalarType::F64 => "float64",
        }
    }
}

/// Decodes `bytes` (values of `ty` in `endian` order; trailing bytes short of a value are
/// ignored) into native voxels by the rule in the module doc.
pub fn decode_scalars(bytes: &[u8], ty: ScalarType, endian: Endian) -> VoxelData {
    macro_rules! values {
        ($t:ty) => {{
            const N: usize = std::mem::size_of::<$t>();
            bytes.chunks_exact(N).map(move |c| {
                let b: [u8; N] = c.try_into().expect("chunk size");
                match endian {
                    Endian::Little => <$t>::from_le_bytes(b),
                    Endian::Big => <$t>::from_be_bytes(b),
                }
            })
        }};
    }
    match ty {
        ScalarType::U8 => VoxelData::U8(bytes.to_vec().into()),
        ScalarType::U16 => VoxelData::U16(values!(u16).collect::<Vec<_>>().into()),
        ScalarType::I16 => VoxelData::I16(values!(i16).collect::<Vec<_>>().into()),
        ScalarType::F32 => VoxelData::F32(values!(f32).collect::<Vec<_>>().into()),
        ScalarType::F64 => {
            VoxelData::F32(values!(f64).map(|v| v as f32).collect::<Vec<_>>().into())
        }
        ScalarType::I8 => narrow(|| values!(i8).map(i128::from), true),
        ScalarType::I32 => narrow(|| values!(i32).map(i128::from), true),
        ScalarType::U32 => narrow(|| values!(u32).map(i128::from), false),
        ScalarType::I64 => narrow(|| values!(i64).map(i128::from), true),
        ScalarType::U64 => narrow(|| values!(u64).map(i128::from), false),
    }
}

/// Integers into the smallest native type that holds them all (two passes: range, then
/// conversion, so no wide intermediate copy is made).
fn narrow<I: Iterator<Item = i128>>(values: impl Fn() -> I, signed: bool) -> VoxelData {
    let (lo, hi) = values().fold((i128::MAX, i128::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let fits = |min: i128, max: i128| lo >= min && hi <= max;
    if lo > hi || fits(0, u8::MAX as i128) {
        return VoxelData::U8(values().map(|v| v as u8).collect::<Vec<_>>().into());
    }
    let i16_fits = fits(i16::MIN as i128, i16::MAX as i128);
    let u16_fits = fits(0, u16::MAX as i128);
    if i16_fits && (signed || !u16_fits) {
        return VoxelData::I16(values().map(|v| v as i16).collect::<Vec<_>>().into());
    }
    if u16_fits {
        return VoxelData::U16(values().map(|v| v as u16).collect::<Vec<_>>().into());
    }
    VoxelData::F32(values().map(|v| v as f32).collect::<Vec<_>>().into())
}

/// Parses whitespace-separated ASCII numbers as values of `ty` and returns them as bytes in
/// little-endian order, ready for [`decode_scalars`]. Reads `count` values, or every value
/// when `count` is `None`; stops at the first token that is not a number of that type and
/// returns it in the error. Integers written as integral floats (`3.0`) are accepted.
pub fn parse_ascii(text: &[u8], ty: ScalarType, count: usize) -> Result<Vec<u8>, AsciiError> {
    let size = ty.size_bytes();
    // A value takes at least two bytes of text (a digit and a separator): never reserve more
    // than the text can hold.
    let mut out = Vec::with_capacity(count.min(text.len() / 2 + 1).saturating_mul(size));
    let mut tokens =
        text.split(|b| b.is_ascii_whitespace() || *b == b',').filter(|t| !t.is_empty());
    for index in 0..count {
        let Some(token) = tokens.next() else {
            return Err(AsciiError::TooFew { found: index, expected: count });
        };
        let bad = || AsciiError::BadToken {
            index,
            token: String::from_utf8_lossy(&token[..token.len().min(32)]).into_owned(),
        };
        let s = std::str::from_utf8(token).map_err(|_| bad())?;
        if ty.is_float() {
            let v: f64 = parse_float(s).ok_or_else(bad)?;
            match ty {
                ScalarType::F32 => out.extend_from_slice(&(v as f32).to_le_bytes()),
                _ => out.extend_from_slice(&v.to_le_bytes()),
            }
            continue;
        }
        let v: i128 = s
            .parse::<i128>()
            .ok()
            .or_else(|| parse_float(s).filter(|f| f.fract() == 0.0).map(|f| f as i128))
            .ok_or_else(bad)?;
        macro_rules! put {
            ($t:ty) => {
                out.extend_from_slice(&<$t>::try_from(v).map_err(|_| bad())?.to_le_bytes())
            };
        }
        match ty {
            ScalarType::I8 => put!(i8),
            ScalarType::U8 => put!(u8),
            ScalarType::I16 => put!(i16),
            ScalarType::U16 => put!(u16),
            ScalarType::I32 => put!(i32),
            ScalarType::U32 => put!(u32),
            ScalarType::I64 => put!(i64),
            ScalarType::U64 => put!(u64),
            ScalarType::F32 | ScalarType::F64 => unreachable!("floats handled above"),
        }
    }
    Ok(out)
}

/// A float, also in the spellings C's `strtod` writes for the special values.
fn parse_float(s: &str) -> Option<f64> {
    s.parse::<f64>().ok().or_else(|| match s.to_ascii_lowercase().as_str() {
        "nan" | "-nan" | "+nan" => Some(f64::NAN),
        "inf" | "+inf" | "infinity" => Some(f64::INFINITY),
        "-inf" | "-infinity" => Some(f64::NEG_INFINITY),
        _ => None,
    })
}

/// What [`parse_ascii`] found wrong.
#[derive(Debug, Clone, PartialEq)]
pub enum AsciiError {
    /// Fewer values than needed.
    TooFew {
        /// Values found.
        found: usize,
        /// Values needed.
        expected: usize,
    },
    /// A token that is not a number of the type.
    BadToken {
        /// Its position.
        index: usize,
        /// The token (at most 32 bytes of it).
        token: String,
    },
}

impl std::fmt::Display for AsciiError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AsciiError::TooFew { found, expected } => {
                write!(f, "{found} values found, {expected} expected")
            }
            AsciiError::BadToken { index, token } => {
                write!(f, "value {index} '{token}' is not a number of the declared type")
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn le<T: Copy, const N: usize>(v: &[T], f: impl Fn(T) -> [u8; N]) -> Vec<u8> {
        v.iter().flat_map(|x| f(*x)).collect()
    }

    #[test]
    fn native_types_are_kept() {
        let d = decode_scalars(&le(&[-5i16, 7], i16::to_be_bytes), ScalarType::I16, Endian::Big);
        assert_eq!(d, VoxelData::I16(vec![-5, 7].into()));
    }

    #[test]
    fn wide_integers_narrow_to_the_smallest_exact_type() {
        let d = decode_scalars(&le(&[0i32, 29], i32::to_le_bytes), ScalarType::I32, Endian::Little);
        assert_eq!(d, VoxelData::U8(vec![0, 29].into()));
        let d = decode_scalars(
            &le(&[-1207i32, 3382], i32::to_le_bytes),
            ScalarType::I32,
            Endian::Little,
        );
        assert_eq!(d, VoxelData::I16(vec![-1207, 3382].into()));
        let d =
            decode_scalars(&le(&[0u32, 60000], u32::to_le_bytes), ScalarType::U32, Endian::Little);
        assert_eq!(d, VoxelData::U16(vec![0, 60000].into()));
        let d =
            decode_scalars(&le(&[0u32, 300], u32::to_le_bytes), ScalarType::U32, Endian::Little);
        assert_eq!(d, VoxelData::U16(vec![0, 300].into()));
        let d =
            decode_scalars(&le(&[-1i64, 70000], i64::to_le_bytes), ScalarType::I64, Endian::Little);
        assert_eq!(d, VoxelData::F32(vec![-1.0, 70000.0].into()));
        let d = decode_scalars(&[0xff, 0x01], ScalarType::I8, Endian::Little);
        assert_eq!(d, VoxelData::I16(vec![-1, 1].into()));
        let d = decode_scalars(&le(&[1.5f64], f64::to_le_bytes), ScalarType::F64, Endian::Little);
        assert_eq!(d, VoxelData::F32(vec![1.5].into()));
    }

    #[test]
    fn ascii_parses_and_reports_bad_tokens() {
        let b = parse_ascii(b" 1 2\n3.0\t-4 ", ScalarType::I16, 4).unwrap();
        assert_eq!(
            decode_scalars(&b, ScalarType::I16, Endian::Little),
            VoxelData::I16(vec![1, 2, 3, -4].into())
        );
        assert!(matches!(
            parse_ascii(b"1 2", ScalarType::U8, 3),
            Err(AsciiError::TooFew { found: 2, .. })
        ));
        assert!(matches!(
            parse_ascii(b"1 x", ScalarType::U8, 2),
            Err(AsciiError::BadToken { index: 1, .. })
        ));
        assert!(matches!(parse_ascii(b"300", ScalarType::U8, 1), Err(AsciiError::BadToken { .. })));
        let b = parse_ascii(b"0.5 nan", ScalarType::F32, 2).unwrap();
        assert_eq!(b.len(), 8);
    }
}
