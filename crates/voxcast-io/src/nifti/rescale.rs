//! Rescaled values (NIfTI `scl_slope`/`scl_inter`, DICOM Rescale Slope/Intercept) into a
//! native voxel type.
//!
//! The rule: when every rescaled value is an exact integer, the data take the smallest
//! native integer type that holds them all (u8 for 0..=255, else i16, else u16); otherwise,
//! or when no integer type holds them, f32.

use voxcast::volume::VoxelData;

use crate::raw::Endian;
use crate::scalar::ScalarType;

/// The values of `bytes` (type `ty`, byte order `endian`) times `slope` plus `inter`.
pub(crate) fn rescale_scalars(
    bytes: &[u8],
    ty: ScalarType,
    endian: Endian,
    slope: f64,
    inter: f64,
) -> VoxelData {
    macro_rules! go {
        ($t:ty) => {{
            const N: usize = std::mem::size_of::<$t>();
            from_real(|| {
                bytes.chunks_exact(N).map(move |c| {
                    let b: [u8; N] = c.try_into().expect("chunk size");
                    let v = match endian {
                        Endian::Little => <$t>::from_le_bytes(b),
                        Endian::Big => <$t>::from_be_bytes(b),
                    };
                    v as f64 * slope + inter
                })
            })
        }};
    }
    match ty {
        ScalarType::I8 => go!(i8),
        ScalarType::U8 => go!(u8),
        ScalarType::I16 => go!(i16),
        ScalarType::U16 => go!(u16),
        ScalarType::I32 => go!(i32),
        ScalarType::U32 => go!(u32),
        ScalarType::I64 => go!(i64),
        ScalarType::U64 => go!(u64),
        ScalarType::F32 => go!(f32),
        ScalarType::F64 => go!(f64),
    }
}

/// Real values into the smallest native type that holds them exactly (two passes over
/// `values`, so no wide copy is made).
pub(crate) fn from_real<I: Iterator<Item = f64>>(values: impl Fn() -> I) -> VoxelData {
    let mut integral = true;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values() {
        if !(v.is_finite() && v.fract() == 0.0) {
            integral = false;
            break;
        }
        lo = lo.min(v);
        hi = hi.max(v);
    }
    let fits = |min: f64, max: f64| integral && lo >= min && hi <= max;
    if fits(0.0, u8::MAX as f64) {
        VoxelData::U8(values().map(|v| v as u8).collect::<Vec<_>>().into())
    } else if fits(i16::MIN as f64, i16::MAX as f64) {
        VoxelData::I16(values().map(|v| v as i16).collect::<Vec<_>>().into())
    } else if fits(0.0, u16::MAX as f64) {
        VoxelData::U16(values().map(|v| v as u16).collect::<Vec<_>>().into())
    } else {
        VoxelData::F32(values().map(|v| v as f32).collect::<Vec<_>>().into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integral_results_stay_integers() {
        let b: Vec<u8> = [0u16, 2863].iter().flat_map(|v| v.to_le_bytes()).collect();
        let d = rescale_scalars(&b, ScalarType::U16, Endian::Little, 1.0, -1024.0);
        assert_eq!(d, VoxelData::I16(vec![-1024, 1839].into()));
        let d = rescale_scalars(&b, ScalarType::U16, Endian::Little, 0.5, 0.0);
        assert_eq!(d, VoxelData::F32(vec![0.0, 1431.5].into()));
        let d = rescale_scalars(&[1, 100], ScalarType::U8, Endian::Little, 2.0, 0.0);
        assert_eq!(d, VoxelData::U8(vec![2, 200].into()));
        let d = rescale_scalars(&[1, 200], ScalarType::U8, Endian::Little, 1000.0, 0.0);
        assert_eq!(d, VoxelData::F32(vec![1000.0, 200000.0].into()));
        let d = rescale_scalars(&[1, 60], ScalarType::U8, Endian::Little, 1000.0, 0.0);
        assert_eq!(d, VoxelData::U16(vec![1000, 60000].into()));
    }
}
