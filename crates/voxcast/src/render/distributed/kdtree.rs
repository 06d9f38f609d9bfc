//! The split of a grid among processes: a kd-tree of half-open cell boxes by recursive
//! bisection, and the visibility order of its leaves for a view.
//!
//! A node of `n` parts is cut across its longest axis (in cells) into `⌊n/2⌋` and `⌈n/2⌉`
//! parts, at the cell in proportion, so any number of parts works and the boxes hold about
//! the same number of cells. Because every level halves the part counts as evenly as they
//! go, the nodes at depth `⌊log₂ n⌋` hold one or two parts each: the "fold" of binary swap
//! pairs exactly those two ([`KdTree::fold_level`]).
//!
//! Positions `x < plane` along the split axis belong to the low child and `x ≥ plane` to
//! the high one ([`crate::volume::Brick`]'s ownership), so a leaf is a brick of its own
//! split, and the near child of a node is the eye's side of the plane (perspective) or the
//! side the rays come from (orthographic) — exact for an eye on the plane too, where no ray
//! crosses it.

use std::ops::Range;

use glam::DVec3;

use crate::camera::Camera;
use crate::volume::{Brick, Geometry};

/// Why a grid cannot be split as asked.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SplitError {
    /// No parts asked for.
    #[error("a grid is split into at least 1 part (0 given)")]
    NoParts,
    /// A box too thin to give every part a cell.
    #[error(
        "a box of {cells:?} cells cannot be split into {parts} parts of at least one cell each: the grid is too small for this many processes"
    )]
    TooFewCells {
        /// The box's cells per axis.
        cells: [usize; 3],
        /// The parts it was to hold.
        parts: usize,
    },
}

/// A grid's kd-tree split into parts, numbered in the tree's order (low child first).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct KdTree {
    dims: [usize; 3],
    nodes: Vec<Node>,
}

/// One node: the parts below it, its cells, and its cut.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Node {
    /// The parts it holds (a leaf: one).
    pub parts: Range<usize>,
    /// Its cells per axis (half-open).
    pub cells: [Range<usize>; 3],
    /// The cut into two children; `None` for a leaf.
    pub split: Option<Split>,
}

/// A node's cut: positions below `plane` along `axis` go to `children[0]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Split {
    /// The axis cut across.
    pub axis: usize,
    /// The cut, in voxel coordinates.
    pub plane: usize,
    /// The low and the high child (node indices).
    pub children: [usize; 2],
}

/// Where the view looks from, in the grid's voxel coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Viewpoint {
    /// A perspective eye.
    Eye(DVec3),
    /// An orthographic view: the rays' direction.
    Direction(DVec3),
}

impl Viewpoint {
    /// `camera`'s viewpoint on `geometry`'s grid.
    pub fn of(camera: &Camera, geometry: &Geometry) -> Self {
        let voxel = geometry.voxel_from_world_affine();
        match camera.eye() {
            Some(eye) => Viewpoint::Eye(voxel.transform_point3(eye)),
            None => Viewpoint::Direction(voxel.transform_vector3(camera.forward())),
        }
    }

    /// True when the low side of `split` is nearer the eye than the high side.
    pub fn low_first(&self, split: &Split) -> bool {
        match self {
            Viewpoint::Eye(e) => e[split.axis] < split.plane as f64,
            Viewpoint::Direction(d) => d[split.axis] >= 0.0,
        }
    }
}

impl KdTree {
    /// Splits a grid of `dims` voxels into `parts` boxes.
    pub fn new(dims: [usize; 3], parts: usize) -> Result<Self, SplitError> {
        if parts == 0 {
            return Err(SplitError::NoParts);
        }
        let cells = dims.map(|n| 0..n.saturating_sub(1));
        let mut tree = KdTree { dims, nodes: Vec::new() };
        tree.build(0..parts, cells)?;
        Ok(tree)
    }

    fn build(
        &mut self,
        parts: Range<usize>,
        cells: [Range<usize>; 3],
    ) -> Result<usize, SplitError> {
        let at = self.nodes.len();
        self.nodes.push(Node { parts: parts.clone(), cells: cells.clone(), split: None });
        let n = parts.len();
        if n == 1 {
            return Ok(at);
        }
        let lengths = cells.clone().map(|r| r.len());
        // The longest axis (the first of equals).
        let axis = (0..3).fold(0, |best, a| if lengths[a] > lengths[best] { a } else { best });
        let low = n / 2;
        if lengths[axis] < 2 {
            return Err(SplitError::TooFewCells { cells: lengths, parts: n });
        }
        let share = ((lengths[axis] as f64) * low as f64 / n as f64).round() as usize;
        let plane = cells[axis].start + share.clamp(1, lengths[axis] - 1);
        let (mut below, mut above) = (cells.clone(), cells);
        below[axis].end = plane;
        above[axis].start = plane;
        let first = self.build(parts.start..parts.start + low, below)?;
        let second = self.build(parts.start + low..parts.end, above)?;
        self.nodes[at].split = Some(Split { axis, plane, children: [first, second] });
        Ok(at)
    }

    /// The grid's voxels per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// How many parts.
    pub fn parts(&self) -> usize {
        self.nodes[0].parts.len()
    }

    /// The nodes; the root first.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// Node `i`.
    pub fn node(&self, i: usize) -> &Node {
        &self.nodes[i]
    }

    /// The leaf of `part`: its index.
    pub fn leaf(&self, part: usize) -> usize {
        let mut at = 0;
        while let Some(s) = &self.nodes[at].split {
            at = s.children[usize::from(!self.nodes[s.children[0]].parts.contains(&part))];
        }
        at
    }

    /// Part `part`'s box, as a brick of this split.
    pub fn part(&self, part: usize) -> Brick {
        let cells = self.nodes[self.leaf(part)].cells.clone();
        Brick::of_box(part, cells, self.dims)
    }

    /// The parts nearest first from `view`: along every ray, a part comes before the parts
    /// behind it.
    pub fn order(&self, view: &Viewpoint) -> Vec<usize> {
        let mut out = Vec::with_capacity(self.parts());
        self.visit(0, view, &mut out);
        out
    }

    fn visit(&self, at: usize, view: &Viewpoint, out: &mut Vec<usize>) {
        match &self.nodes[at].split {
            None => out.push(self.nodes[at].parts.start),
            Some(s) => {
                let [a, b] =
                    if view.low_first(s) { s.children } else { [s.children[1], s.children[0]] };
                self.visit(a, view, out);
                self.visit(b, view, out);
            }
        }
    }

    /// The depth `⌊log₂ n⌋` of the fold and its nodes, low first: each holds one or two
    /// parts (leaves, or a node over two leaves).
    pub fn fold_level(&self) -> (u32, Vec<usize>) {
        let depth = self.parts().ilog2();
        let mut level = vec![0];
        for _ in 0..depth {
            level = level
                .iter()
                .flat_map(|&i| self.nodes[i].split.expect("levels above the fold are cut").children)
                .collect();
        }
        (depth, level)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every cell belongs to exactly one part, for any number of parts; the fold level
    /// holds one or two parts per node.
    #[test]
    fn parts_cover_the_grid_once_and_fold_by_pairs() {
        let dims = [13, 9, 7];
        for n in 1..=12 {
            let tree = KdTree::new(dims, n).unwrap();
            assert_eq!(tree.parts(), n);
            let mut seen = vec![0u32; 12 * 8 * 6];
            for p in 0..n {
                let b = tree.part(p);
                assert_eq!(b.index[0], p);
                for k in b.owned[2].clone() {
                    for j in b.owned[1].clone() {
                        for i in b.owned[0].clone() {
                            seen[i + 12 * (j + 8 * k)] += 1;
                        }
                    }
                }
            }
            assert!(seen.iter().all(|&c| c == 1), "{n} parts");
            let (depth, level) = tree.fold_level();
            assert_eq!(level.len(), 1 << depth);
            assert!(level.iter().all(|&i| (1..=2).contains(&tree.node(i).parts.len())));
            let sizes: Vec<usize> =
                (0..n).map(|p| tree.part(p).owned.iter().map(|r| r.len()).product()).collect();
            let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
            assert!(*hi <= 3 * lo, "{n} parts: uneven {sizes:?}");
        }
        assert_eq!(KdTree::new(dims, 0), Err(SplitError::NoParts));
        assert!(matches!(KdTree::new([3, 3, 2], 5), Err(SplitError::TooFewCells { .. })));
    }

    /// Nearest first: from an eye inside part p's box, p comes first; orthographic views
    /// along +x put the lowest x first.
    #[test]
    fn the_order_starts_where_the_eye_is() {
        let tree = KdTree::new([33, 17, 9], 6).unwrap();
        for p in 0..6 {
            let b = tree.part(p);
            let centre = DVec3::from(std::array::from_fn::<f64, 3, _>(|a| {
                (b.owned[a].start + b.owned[a].end) as f64 / 2.0
            }));
            let order = tree.order(&Viewpoint::Eye(centre));
            assert_eq!(order[0], p);
            let mut sorted = order.clone();
            sorted.sort();
            assert_eq!(sorted, (0..6).collect::<Vec<_>>());
        }
        let order = tree.order(&Viewpoint::Direction(DVec3::X));
        let starts: Vec<usize> = order.iter().map(|&p| tree.part(p).owned[0].start).collect();
        assert_eq!(starts[0], 0);
    }
}
