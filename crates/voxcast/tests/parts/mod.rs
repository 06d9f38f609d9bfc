//! What the brick-path and sort-last tests share: a smooth, asymmetric field, its transfer
//! function, and images as 16-bit output levels.
#![allow(dead_code)] // each test binary uses a different subset

use voxcast::classify::{ColorPoint, OpacityPoint, TransferFunction};
use voxcast::volume::Geometry;
use voxcast::{Image, Volume, VoxelType};

/// A smooth, asymmetric field on an anisotropic grid (values 0 … 1000).
pub fn field(dims: [usize; 3], voxel_type: VoxelType) -> Volume {
    let g = Geometry::with_spacing(dims, [1.0, 0.8, 1.3]).unwrap();
    let c = dims.map(|n| (n as f64 - 1.0) / 2.0);
    Volume::from_fn(g, voxel_type, move |i, j, k| {
        let (x, y, z) =
            ((i as f64 - c[0]) / c[0], (j as f64 - c[1]) / c[1], (k as f64 - c[2]) / c[2]);
        let r = (x * x + 0.7 * y * y + 1.3 * z * z).sqrt();
        let ripple = 0.5 + 0.5 * (5.0 * x + 3.0 * y * z + 2.0).sin();
        (1000.0 * ((1.0 - r).max(0.0) * 0.8 + 0.2 * ripple * (1.0 - r).max(0.0))) as f32
    })
}

pub fn transfer() -> TransferFunction {
    TransferFunction::new(
        vec![
            ColorPoint { value: 0.0, rgb: [0.1, 0.2, 0.9] },
            ColorPoint { value: 500.0, rgb: [0.9, 0.8, 0.2] },
            ColorPoint { value: 1000.0, rgb: [1.0, 0.3, 0.2] },
        ],
        vec![
            OpacityPoint { value: 100.0, alpha: 0.0 },
            OpacityPoint { value: 600.0, alpha: 0.3 },
            OpacityPoint { value: 1000.0, alpha: 0.8 },
        ],
    )
    .unwrap()
}

/// The channels as a 16-bit PNG stores them.
pub fn levels(image: &Image) -> Vec<u16> {
    image
        .pixels()
        .iter()
        .flat_map(|p| p.to_array())
        .map(|c| (c.clamp(0.0, 1.0) * 65535.0).round() as u16)
        .collect()
}
