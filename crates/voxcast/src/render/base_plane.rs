//! The base plane: the volume face most perpendicular to the view, shared by the strategies
//! that work slice by slice (shear-warp, slice stacks, splatting sheets, ray templates).

use glam::DVec3;

/// The voxel axis along which the voxel-space direction `d` runs fastest, and whether it runs
/// towards increasing index along it. Ties go to the lowest axis.
pub(crate) fn principal_axis(d: DVec3) -> (usize, bool) {
    let a = d.abs();
    let axis = if a.x >= a.y && a.x >= a.z {
        0
    } else if a.y >= a.z {
        1
    } else {
        2
    };
    (axis, d[axis] >= 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picks_the_dominant_axis_and_its_sense() {
        assert_eq!(principal_axis(DVec3::new(0.2, -0.9, 0.3)), (1, false));
        assert_eq!(principal_axis(DVec3::new(0.5, 0.5, 0.1)), (0, true));
        assert_eq!(principal_axis(DVec3::new(0.0, 0.0, -1.0)), (2, false));
    }
}
