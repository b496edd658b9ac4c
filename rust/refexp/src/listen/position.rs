//! Positions among the candidates along an axis, and the ranking every position-like
//! qualifier shares (nearest, farthest: [`super::proximity`]).
//!
//! Along an axis each candidate has a key and an extent: the centre's x and the box width
//! (X), the centre's y and the height (Y), and for depth the measured depth with an extent of
//! twice [`crate::relation::DEPTH_GAP`] (so that [`super::POSITION_GAP`] extents are one
//! depth gap), or without depth the bottom edge (lower in the image is nearer) and the
//! height; for size the logarithm of the box area, with an extent that makes
//! [`POSITION_GAP`] extents an area ratio of [`SIZE_RATIO`]. Ranked from one end, the object at the rank scores 1 for the soft listener and
//! every other `exp(-gap)`, `gap` its distance to it in mean extents of the two; the strict
//! listener takes the ranked object when its neighbours are at least
//! [`super::POSITION_GAP`] extents away.

use super::POSITION_GAP;

/// The area ratio at which the strict listener takes one object as clearly bigger than
/// another ("the big cup"): sizes are compared by the logarithm of the box area, with an
/// extent such that [`POSITION_GAP`] extents are this ratio.
pub const SIZE_RATIO: f32 = 2.0;
use crate::grammar::{Axis, Position};
use crate::relation::DEPTH_GAP;
use crate::scene::Scene;
use std::rc::Rc;

/// One candidate along an axis: the object, its key, its extent.
pub type Entry = (usize, f32, f32);

/// The candidates along `axis`, in increasing key (ties: the lower index first); for depth,
/// nearest first.
pub fn along(scene: &Scene, candidates: &[usize], axis: Axis) -> Vec<Entry> {
    let mut v: Vec<Entry> = candidates.iter().map(|&o| entry(scene, o, axis)).collect();
    sort_along(&mut v);
    v
}

/// [`along`] as a shared list, made in place (one allocation).
pub fn along_shared(scene: &Scene, candidates: &[usize], axis: Axis) -> Rc<[Entry]> {
    let mut v: Rc<[Entry]> = candidates.iter().map(|&o| entry(scene, o, axis)).collect();
    match Rc::get_mut(&mut v) {
        Some(v) => sort_along(v),
        // Never: the list was just made, so nothing else holds it.
        None => return along(scene, candidates, axis).into(),
    }
    v
}

/// Object `o`'s entry along `axis`.
fn entry(scene: &Scene, o: usize, axis: Axis) -> Entry {
    let b = scene.boxes();
    let c = scene.centre(o);
    match axis {
        Axis::X => (o, c.x, b[o][2]),
        Axis::Y => (o, c.y, b[o][3]),
        Axis::Depth => match scene.depth() {
            Some(d) => (o, d[o], 2.0 * DEPTH_GAP),
            None => (o, -(b[o][1] + b[o][3]), b[o][3]),
        },
        Axis::Size => (
            o,
            (b[o][2] * b[o][3]).max(1e-12).ln(),
            SIZE_RATIO.ln() / POSITION_GAP,
        ),
    }
}

/// Entries in order along their axis (ties by object).
pub fn sort_along(v: &mut [Entry]) {
    v.sort_by(order_of);
}

/// The order of two entries along their axis: by key, ties by object.
pub fn order_of(a: &Entry, b: &Entry) -> std::cmp::Ordering {
    a.1.total_cmp(&b.1).then(a.0.cmp(&b.0))
}

/// Whether the strict listener takes `meant` apart from its neighbours in an order (the one
/// before it and the one after, where there are such): each at least [`POSITION_GAP`]
/// extents away.
pub fn clear_of(meant: Entry, neighbours: [Option<&Entry>; 2]) -> bool {
    neighbours
        .into_iter()
        .flatten()
        .all(|&n| gap(n, meant) >= POSITION_GAP)
}

/// Gap between two entries in mean extents (a zero extent counts as a tiny one).
pub fn gap(a: Entry, b: Entry) -> f32 {
    (a.1 - b.1).abs() / (0.5 * (a.2 + b.2)).max(1e-6)
}

/// Soft and strict scores, by candidate, of "the one at `rank` of `order`" (`order` counted
/// from the end meant). Candidates missing from `order` score 0.
pub fn ranked(candidates: &[usize], order: &[Entry], rank: usize) -> (Vec<f32>, Vec<f32>) {
    let Some(&meant) = order.get(rank) else {
        return (vec![0.0; candidates.len()], vec![0.0; candidates.len()]);
    };
    let prev = rank.checked_sub(1).and_then(|k| order.get(k));
    let next = order.get(rank + 1);
    let clear = clear_of(meant, [prev, next]);
    let soft = candidates
        .iter()
        .map(|&o| match order.iter().find(|e| e.0 == o) {
            Some(_) if o == meant.0 => 1.0,
            Some(&e) => (-gap(e, meant)).exp(),
            None => 0.0,
        })
        .collect();
    let strict = candidates
        .iter()
        .map(|&o| f32::from(u8::from(clear && o == meant.0)))
        .collect();
    (soft, strict)
}

/// "The k-th from the end" among `candidates` (in the camera's frame).
pub fn position(scene: &Scene, candidates: &[usize], p: Position) -> (Vec<f32>, Vec<f32>) {
    position_in(candidates, &along(scene, candidates, p.axis), p)
}

/// [`position`] given the candidates' order along the position's axis ([`along`]).
pub fn position_in(candidates: &[usize], order: &[Entry], p: Position) -> (Vec<f32>, Vec<f32>) {
    // From the end, rank k is place len - 1 - k from the start, and its two neighbours are
    // the same two objects: the scores are those of that place.
    let at = if p.from_end {
        order.len().checked_sub(p.rank + 1).unwrap_or(order.len())
    } else {
        p.rank
    };
    ranked(candidates, order, at)
}

/// "The middle one" along `axis`: the central one of an odd number of candidates; with an
/// even number, the two central ones tie (and the strict listener takes neither).
pub fn middle(scene: &Scene, candidates: &[usize], axis: Axis) -> (Vec<f32>, Vec<f32>) {
    middle_in(candidates, &along(scene, candidates, axis))
}

/// [`middle`] given the candidates' order along the axis ([`along`]).
pub fn middle_in(candidates: &[usize], order: &[Entry]) -> (Vec<f32>, Vec<f32>) {
    let n = order.len();
    if n < 3 {
        return (vec![0.0; candidates.len()], vec![0.0; candidates.len()]);
    }
    let (soft, strict) = ranked(candidates, order, n / 2);
    if n % 2 == 1 {
        return (soft, strict);
    }
    let (other, _) = ranked(candidates, order, n / 2 - 1);
    let soft = soft.iter().zip(&other).map(|(a, b)| a.max(*b)).collect();
    (soft, vec![0.0; candidates.len()])
}

/// The rank of `t` among `members` along a position's axis counted from its end (0: the
/// first from that end).
pub fn rank_of(scene: &Scene, members: &[usize], t: usize, axis: Axis, from_end: bool) -> usize {
    let mut order = along(scene, members, axis);
    if from_end {
        order.reverse();
    }
    order.iter().position(|e| e.0 == t).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::testnet::scene;

    #[test]
    fn positions_need_a_clear_ordering() {
        // Two cups left of a book (one near, one far), level with each other.
        let s = scene(
            &[
                [0.05, 0.30, 0.08, 0.10],
                [0.40, 0.30, 0.08, 0.10],
                [0.55, 0.28, 0.15, 0.15],
            ],
            &["cup", "cup", "book"],
        );
        let at = |axis, from_end, rank| Position {
            axis,
            from_end,
            rank,
        };
        let (soft, strict) = position(&s, &[0, 1], at(Axis::X, false, 0));
        assert_eq!(strict, vec![1.0, 0.0]);
        assert!(soft[0] == 1.0 && soft[1] < 0.02);
        assert_eq!(
            position(&s, &[0, 1], at(Axis::X, false, 1)).1,
            vec![0.0, 1.0]
        );
        // Level along y: no clear top one.
        let (soft, strict) = position(&s, &[0, 1], at(Axis::Y, false, 0));
        assert_eq!(strict, vec![0.0, 0.0]);
        assert!(soft[1] > 0.99);
        // Past the class: nobody.
        assert_eq!(
            position(&s, &[0, 1], at(Axis::X, false, 2)).0,
            vec![0.0, 0.0]
        );
        assert_eq!(rank_of(&s, &[0, 1], 1, Axis::X, true), 0);
    }

    #[test]
    fn the_middle_of_three_and_depth_by_the_bottom_edge() {
        let s = scene(
            &[
                [0.10, 0.40, 0.1, 0.1],
                [0.45, 0.40, 0.1, 0.1],
                [0.80, 0.40, 0.1, 0.1],
                [0.45, 0.70, 0.1, 0.2],
            ],
            &["cup", "cup", "cup", "book"],
        );
        assert_eq!(middle(&s, &[0, 1, 2], Axis::X).1, vec![0.0, 1.0, 0.0]);
        assert_eq!(middle(&s, &[0, 1], Axis::X).1, vec![0.0, 0.0]);
        // The book's bottom edge is the lowest: it is the front one.
        let front = Position {
            axis: Axis::Depth,
            from_end: false,
            rank: 0,
        };
        assert_eq!(position(&s, &[1, 3], front).1, vec![0.0, 1.0]);
        let deep = s.clone().with_depth(&[1.0, 2.0, 1.0, 3.0]).unwrap();
        assert_eq!(position(&deep, &[1, 3], front).1, vec![1.0, 0.0]);
    }
}
