//! Compositing the parts' partial images across processes, in the kd-tree's visibility
//! order, over a [`Link`] between them (MPI in `voxcast-cli`'s `mpi` feature; threads in
//! the tests).
//!
//! - **Tree** (the reference): post-order over the kd-tree; at each node the holder of the
//!   high child (its first part) sends its whole image to the holder of the low child, which
//!   combines the two, nearer first by the node's plane. Part 0 ends with the image.
//! - **Binary swap** (Ma et al. 1994): the pairs at the fold level (depth `⌊log₂ n⌋`, see
//!   [`KdTree::fold_level`]) first combine into one (the usual fold for counts that are not
//!   powers of two); then, level by level up the tree, partners swap halves of the pixels
//!   they hold and each combines the half it keeps, so that every process composites a
//!   share; part 0 gathers the shares.
//!
//! Pixels combine by [`Partial::combine`], which is associative: any grouping that keeps
//! the visibility order gives the image of compositing the parts one after another.

use std::ops::Range;

use glam::Vec4;

use super::kdtree::{KdTree, Viewpoint};
use crate::render::bricks::Partial;

/// How the processes send one another pixels (f32, four per pixel). Process `rank` renders
/// part `rank` of the kd-tree. Sends may block until the matching receive.
pub trait Link {
    /// This process.
    fn rank(&self) -> usize;
    /// How many there are.
    fn size(&self) -> usize;
    /// Sends `data` to `to`.
    fn send(&mut self, to: usize, data: &[f32]);
    /// Receives `len` values from `from`.
    fn receive(&mut self, from: usize, len: usize) -> Vec<f32>;
    /// Sends `data` to `with` and receives `len` values from it, at once (no deadlock when
    /// both do it).
    fn exchange(&mut self, with: usize, data: &[f32], len: usize) -> Vec<f32>;
}

/// The compositing algorithm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Compositing {
    /// Ordered tree reduction of whole images (the reference).
    #[default]
    Tree,
    /// Binary swap with the fold for counts that are not powers of two.
    BinarySwap,
}

impl Compositing {
    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Compositing::Tree => "tree",
            Compositing::BinarySwap => "binary-swap",
        }
    }
}

impl std::str::FromStr for Compositing {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "tree" => Ok(Compositing::Tree),
            "binary-swap" => Ok(Compositing::BinarySwap),
            _ => Err(format!("compositing '{s}' must be tree or binary-swap")),
        }
    }
}

impl std::fmt::Display for Compositing {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Composites every process's partial `image` (all pixels of the frame, row by row) of
/// `kind` seen from `view`: the whole composite on process 0, `None` elsewhere. Every
/// process of `link` must call it with the same tree, view, kind, algorithm and size.
pub fn composite(
    link: &mut dyn Link,
    tree: &KdTree,
    view: &Viewpoint,
    kind: Partial,
    image: Vec<Vec4>,
    algorithm: Compositing,
) -> Option<Vec<Vec4>> {
    assert_eq!(link.size(), tree.parts(), "one process per part");
    let mut image = image;
    match algorithm {
        Compositing::Tree => {
            let me = link.rank();
            reduce(link, tree, view, kind, 0, &mut image);
            (me == 0).then_some(image)
        }
        Compositing::BinarySwap => binary_swap(link, tree, view, kind, image),
    }
}

/// The tree reduction below node `at`, for this process's part.
fn reduce(
    link: &mut dyn Link,
    tree: &KdTree,
    view: &Viewpoint,
    kind: Partial,
    at: usize,
    image: &mut [Vec4],
) {
    let Some(split) = tree.node(at).split else { return };
    let me = link.rank();
    let [low, high] = split.children.map(|c| tree.node(c).parts.clone());
    let child = if low.contains(&me) { split.children[0] } else { split.children[1] };
    reduce(link, tree, view, kind, child, image);
    if me == high.start {
        link.send(low.start, &flatten(image));
    } else if me == low.start {
        let other = link.receive(high.start, image.len() * 4);
        merge(kind, image, &other, view.low_first(&split));
    }
}

/// Binary swap: the fold, the swaps up the tree, the gather on process 0.
fn binary_swap(
    link: &mut dyn Link,
    tree: &KdTree,
    view: &Viewpoint,
    kind: Partial,
    mut image: Vec<Vec4>,
) -> Option<Vec<Vec4>> {
    let me = link.rank();
    let (depth, level) = tree.fold_level();
    let slot = level
        .iter()
        .position(|&i| tree.node(i).parts.contains(&me))
        .expect("every part is below the fold level");
    let holder = |s: usize| tree.node(level[s]).parts.start;
    // The fold: the second of a pair hands its image to the first.
    if let Some(split) = tree.node(level[slot]).split {
        let [low, high] = split.children.map(|c| tree.node(c).parts.start);
        if me == high {
            link.send(low, &flatten(&image));
            return None;
        }
        let other = link.receive(high, image.len() * 4);
        merge(kind, &mut image, &other, view.low_first(&split));
    }
    let pixels = image.len();
    let mut piece = 0..pixels;
    for stage in 1..=depth {
        let bit = slot >> (stage - 1) & 1;
        let split = tree
            .node(ancestor(tree, slot, depth, depth - stage))
            .split
            .expect("nodes above the fold are cut");
        let partner = holder(slot ^ (1 << (stage - 1)));
        let (keep, give) = halves(&piece, bit);
        let got = link.exchange(partner, &flatten(&image[give]), keep.len() * 4);
        let mine_near = (bit == 0) == view.low_first(&split);
        merge(kind, &mut image[keep.clone()], &got, mine_near);
        piece = keep;
    }
    if me != 0 {
        link.send(0, &flatten(&image[piece]));
        return None;
    }
    for s in 1..level.len() {
        let range = piece_of(s, pixels, depth);
        let got = link.receive(holder(s), range.len() * 4);
        for (p, v) in image[range].iter_mut().zip(got.chunks_exact(4)) {
            *p = Vec4::from_slice(v);
        }
    }
    Some(image)
}

/// The node at `at_depth` above fold slot `slot` (whose bits, highest first, are its path
/// from the root).
fn ancestor(tree: &KdTree, slot: usize, depth: u32, at_depth: u32) -> usize {
    let mut at = 0;
    for t in 0..at_depth {
        let bit = slot >> (depth - 1 - t) & 1;
        at = tree.node(at).split.expect("nodes above the fold are cut").children[bit];
    }
    at
}

/// The half of `piece` a slot keeps (`bit` 0: the first) and the half it gives.
fn halves(piece: &Range<usize>, bit: usize) -> (Range<usize>, Range<usize>) {
    let mid = piece.start + piece.len() / 2;
    let (first, second) = (piece.start..mid, mid..piece.end);
    if bit == 0 {
        (first, second)
    } else {
        (second, first)
    }
}

/// The pixels fold slot `slot` holds after the swaps.
fn piece_of(slot: usize, pixels: usize, depth: u32) -> Range<usize> {
    let mut piece = 0..pixels;
    for stage in 1..=depth {
        piece = halves(&piece, slot >> (stage - 1) & 1).0;
    }
    piece
}

/// Combines `other` (f32 × 4 per pixel) into `mine`, `mine` nearer the eye or not.
fn merge(kind: Partial, mine: &mut [Vec4], other: &[f32], mine_near: bool) {
    for (m, o) in mine.iter_mut().zip(other.chunks_exact(4)) {
        let o = Vec4::from_slice(o);
        *m = if mine_near { kind.combine(*m, o) } else { kind.combine(o, *m) };
    }
}

/// The pixels as f32, four each.
fn flatten(pixels: &[Vec4]) -> Vec<f32> {
    pixels.iter().flat_map(|p| p.to_array()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pieces after the swaps tile the image.
    #[test]
    fn the_pieces_tile_the_image() {
        for depth in 0..5 {
            let mut seen = vec![0; 1001];
            for s in 0..1 << depth {
                for p in piece_of(s, 1001, depth) {
                    seen[p] += 1;
                }
            }
            assert!(seen.iter().all(|&n| n == 1), "depth {depth}");
        }
    }
}
