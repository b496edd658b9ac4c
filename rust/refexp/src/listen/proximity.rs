//! Nearest, farthest and between.
//!
//! * **Nearest to an object**: each candidate's distance to the nearest object the landmark
//!   phrase means (between box centres, normalised units), ranked like a position from the
//!   smallest, with the candidate's size (the square root of its box area) as its extent:
//!   the nearest scores 1, the others `exp(-gap)`; strict when the runner-up is at least
//!   [`super::POSITION_GAP`] sizes farther. "next to", "beside", "near", "by", "close to",
//!   "nearest to" and "closest to" all mean this.
//! * **Farthest**: the same from the largest distance ("far from", "farthest from").
//! * **Nearest to a person**: nearness to the camera (measured depth, else the bottom edge:
//!   lower in the image is nearer), reversed for a person facing the camera.
//! * **Between A and B**: a candidate's centre projected on the segment from an A's centre
//!   to a B's lies a share t along it and at a distance p from it: the strict rule holds for
//!   0.1 <= t <= 0.9 and p <= half the segment's length L; the soft score is `exp(-p / (0.5
//!   L))` for 0 <= t <= 1 and p <= 0.5 L, else 0 (not between at all). The best pair of A and
//!   B counts.

use super::position::{along, clear_of, order_of, ranked, sort_along, Entry};
use crate::scene::Scene;

/// The distance between two objects' box centres.
pub fn distance(scene: &Scene, a: usize, b: usize) -> f32 {
    nalgebra::distance(&scene.centre(a), &scene.centre(b))
}

fn size(scene: &Scene, o: usize) -> f32 {
    scene.area(o).sqrt()
}

/// Soft and strict scores of "the candidate nearest (`farthest`: farthest from) an object of
/// `landmarks`". A candidate with no landmark but itself scores 0.
pub fn to_objects(
    scene: &Scene,
    candidates: &[usize],
    landmarks: &[usize],
    farthest: bool,
) -> (Vec<f32>, Vec<f32>) {
    let mut order: Vec<Entry> = Vec::with_capacity(candidates.len());
    order.extend(
        candidates
            .iter()
            .filter_map(|&o| to_landmark(scene, o, landmarks, farthest)),
    );
    sort_along(&mut order);
    ranked(candidates, &order, 0)
}

/// Whether the strict listener of [`to_objects`] takes `t` alone (its strict score is 1 for
/// `t` and 0 for every other candidate): the first two candidates in its order are all it
/// needs, so none is sorted and no soft score is made.
pub fn to_objects_alone(
    scene: &Scene,
    candidates: &[usize],
    landmarks: &[usize],
    farthest: bool,
    t: usize,
) -> bool {
    let (mut first, mut second): (Option<Entry>, Option<Entry>) = (None, None);
    for e in candidates
        .iter()
        .filter_map(|&o| to_landmark(scene, o, landmarks, farthest))
    {
        if first.is_none_or(|f| order_of(&e, &f).is_lt()) {
            second = first;
            first = Some(e);
        } else if second.is_none_or(|s| order_of(&e, &s).is_lt()) {
            second = Some(e);
        }
    }
    first.is_some_and(|f| f.0 == t && clear_of(f, [None, second.as_ref()]))
}

/// Candidate `o`'s entry in the order of "nearest to (`farthest`: from) an object of
/// `landmarks`": its distance to the nearest of them but itself (negated for farthest) and
/// its size; None with no landmark but itself.
fn to_landmark(scene: &Scene, o: usize, landmarks: &[usize], farthest: bool) -> Option<Entry> {
    let d = landmarks
        .iter()
        .filter(|&&v| v != o)
        .map(|&v| distance(scene, o, v))
        .reduce(f32::min)?;
    Some((o, if farthest { -d } else { d }, size(scene, o)))
}

/// Soft and strict scores of "the candidate nearest (`farthest`) to a person": `facing` for
/// a person across from the camera.
pub fn to_person(
    scene: &Scene,
    candidates: &[usize],
    facing: bool,
    farthest: bool,
) -> (Vec<f32>, Vec<f32>) {
    let mut order = along(scene, candidates, crate::grammar::Axis::Depth);
    if facing != farthest {
        order.reverse();
    }
    ranked(candidates, &order, 0)
}

/// Soft and strict scores of "the candidate between an object of `a` and one of `b`".
pub fn between(
    scene: &Scene,
    candidates: &[usize],
    a: &[usize],
    b: &[usize],
) -> (Vec<f32>, Vec<f32>) {
    let mut soft = Vec::with_capacity(candidates.len());
    let mut strict = Vec::with_capacity(candidates.len());
    for &o in candidates {
        let (mut best, mut holds) = (0.0f32, false);
        for_segments(scene, o, a, b, |t, p, len| {
            // Beyond either end, or farther off the line than half the segment, it is not
            // between at all.
            if (0.0..=1.0).contains(&t) && p <= 0.5 * len {
                best = best.max((-p / (0.5 * len)).exp());
            }
            holds |= strictly_between(t, p, len);
            false
        });
        soft.push(best);
        strict.push(f32::from(u8::from(holds)));
    }
    (soft, strict)
}

/// Whether the strict rule of [`between`] holds for candidate `o` (its strict score is 1),
/// without the soft score.
pub fn between_holds(scene: &Scene, o: usize, a: &[usize], b: &[usize]) -> bool {
    let mut holds = false;
    for_segments(scene, o, a, b, |t, p, len| {
        holds = strictly_between(t, p, len);
        holds
    });
    holds
}

/// The strict rule of "between" for a centre a share `t` along a segment of length `len`
/// and `p` off it.
fn strictly_between(t: f32, p: f32, len: f32) -> bool {
    (0.1..=0.9).contains(&t) && p <= 0.5 * len
}

/// Calls `each(t, p, len)` for `o`'s centre against every segment from an object of `a` to
/// one of `b` (neither `o`, nor the same object twice, nor of no length): the share `t` of
/// the segment its projection lies along, its distance `p` off the line, the segment's
/// length. Stops once `each` returns true.
fn for_segments(
    scene: &Scene,
    o: usize,
    a: &[usize],
    b: &[usize],
    mut each: impl FnMut(f32, f32, f32) -> bool,
) {
    let c = scene.centre(o);
    for &u in a.iter().filter(|&&u| u != o) {
        for &v in b.iter().filter(|&&v| v != o && v != u) {
            let (pu, pv) = (scene.centre(u), scene.centre(v));
            let seg = pv - pu;
            let len = seg.norm();
            if len <= 1e-6 {
                continue;
            }
            let t = (c - pu).dot(&seg) / (len * len);
            let p = (c - (pu + seg * t)).norm();
            if each(t, p, len) {
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::testnet::scene;

    fn row() -> Scene {
        // A book, two cups (one beside it, one far), a plate far right.
        scene(
            &[
                [0.30, 0.40, 0.10, 0.10],
                [0.45, 0.40, 0.08, 0.08],
                [0.85, 0.40, 0.08, 0.08],
                [0.10, 0.40, 0.10, 0.10],
            ],
            &["book", "cup", "cup", "plate"],
        )
    }

    #[test]
    fn nearest_and_farthest_need_a_clear_margin() {
        let s = row();
        assert_eq!(to_objects(&s, &[1, 2], &[0], false).1, vec![1.0, 0.0]);
        assert_eq!(to_objects(&s, &[1, 2], &[0], true).1, vec![0.0, 1.0]);
        // No landmark but itself: nothing.
        assert_eq!(to_objects(&s, &[0], &[0], false).0, vec![0.0]);
        // Nearest to a person beside the camera: the lowest bottom edge.
        let t = scene(
            &[[0.1, 0.1, 0.1, 0.1], [0.5, 0.6, 0.1, 0.1]],
            &["cup", "cup"],
        );
        assert_eq!(to_person(&t, &[0, 1], false, false).1, vec![0.0, 1.0]);
        assert_eq!(to_person(&t, &[0, 1], true, false).1, vec![1.0, 0.0]);
    }

    #[test]
    fn between_two_objects() {
        let s = row();
        // The book lies between the plate and the first cup; the far cup does not.
        let (soft, strict) = between(&s, &[0, 2], &[3], &[1]);
        assert_eq!(strict, vec![1.0, 0.0]);
        assert!(soft[0] > 0.9 && soft[1] < soft[0]);
    }
}
