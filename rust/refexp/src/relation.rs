//! The six spatial relations, in the paper's order, with their words and the paper's
//! geometric rules (its figure "Simple logical rules for relations").
//!
//! Image axes: x grows to the right, y grows downwards. "to the left of" is image-left;
//! "in front of" means lower in the image (the paper's 2D proxy for depth), unless the scene
//! has measured depth (see [`Relation::depth_rule_holds`]).

use crate::geom::BoxXywh;

/// A spatial relation "target REL reference".
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[repr(u8)]
pub enum Relation {
    RightOf = 0,
    LeftOf = 1,
    OnTopOf = 2,
    AtBottomOf = 3,
    InFrontOf = 4,
    Behind = 5,
}

/// Number of relations (the RPN's output width, the RIN's one-hot width).
pub const COUNT: usize = 6;

/// With measured depth, "a in front of b" needs a to be at least this much nearer to the
/// camera than b, in metres (and "behind" this much farther).
pub const DEPTH_GAP: f32 = 0.1;

/// Whose left and whose front the words mean.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
pub enum Frame {
    /// The camera's (the image's): "to the left of" is image-left, "in front of" nearer to
    /// the camera.
    #[default]
    Camera,
    /// A listener facing the camera: left and right swap, and so do in front of and behind.
    Facing,
}

impl Frame {
    /// The name used in the API.
    pub fn name(self) -> &'static str {
        match self {
            Frame::Camera => "camera",
            Frame::Facing => "facing",
        }
    }

    /// Parses [`Frame::name`].
    pub fn parse(s: &str) -> Option<Frame> {
        [Frame::Camera, Frame::Facing]
            .into_iter()
            .find(|f| f.name() == s)
    }
}

impl Relation {
    /// All relations in the paper's order R = (right, left, on top, at the bottom, in front, behind).
    pub const ALL: [Relation; COUNT] = [
        Relation::RightOf,
        Relation::LeftOf,
        Relation::OnTopOf,
        Relation::AtBottomOf,
        Relation::InFrontOf,
        Relation::Behind,
    ];

    /// Position in [`Relation::ALL`] (the network index).
    pub fn index(self) -> usize {
        self as usize
    }

    /// The relation at network index `i`.
    pub fn from_index(i: usize) -> Option<Relation> {
        Self::ALL.get(i).copied()
    }

    /// Stable identifier used in the API, JSON and weights metadata.
    pub fn key(self) -> &'static str {
        match self {
            Relation::RightOf => "right_of",
            Relation::LeftOf => "left_of",
            Relation::OnTopOf => "on_top_of",
            Relation::AtBottomOf => "at_bottom_of",
            Relation::InFrontOf => "in_front_of",
            Relation::Behind => "behind",
        }
    }

    /// The relation whose [`Relation::key`] is `key`.
    pub fn from_key(key: &str) -> Option<Relation> {
        Self::ALL.into_iter().find(|r| r.key() == key)
    }

    /// The words said between the two noun phrases.
    pub fn phrase(self) -> &'static str {
        match self {
            Relation::RightOf => "to the right of",
            Relation::LeftOf => "to the left of",
            Relation::OnTopOf => "on top of",
            Relation::AtBottomOf => "at the bottom of",
            Relation::InFrontOf => "in front of",
            Relation::Behind => "behind",
        }
    }

    /// The relation a horizontally mirrored scene (x -> 1 - x - w) gives: left and right swap.
    pub fn mirrored(self) -> Relation {
        match self {
            Relation::RightOf => Relation::LeftOf,
            Relation::LeftOf => Relation::RightOf,
            other => other,
        }
    }

    /// The relation a listener in `frame` uses for what the camera sees as `self` (the map is
    /// its own inverse).
    pub fn in_frame(self, frame: Frame) -> Relation {
        match (frame, self) {
            (Frame::Camera, r) => r,
            (Frame::Facing, Relation::RightOf) => Relation::LeftOf,
            (Frame::Facing, Relation::LeftOf) => Relation::RightOf,
            (Frame::Facing, Relation::InFrontOf) => Relation::Behind,
            (Frame::Facing, Relation::Behind) => Relation::InFrontOf,
            (Frame::Facing, r) => r,
        }
    }

    /// With measured depths `dt`, `dr` (metres from the camera) of target and reference: for
    /// in front of / behind, whether the target is [`DEPTH_GAP`] nearer / farther and the two
    /// boxes overlap laterally (their x extents intersect: one stands before the other, not
    /// beside it). None for the four other relations, which depth does not decide.
    pub fn depth_rule_holds(self, t: &BoxXywh, r: &BoxXywh, dt: f32, dr: f32) -> Option<bool> {
        let overlap = t[0] < r[0] + r[2] && r[0] < t[0] + t[2];
        match self {
            Relation::InFrontOf => Some(overlap && dr - dt >= DEPTH_GAP),
            Relation::Behind => Some(overlap && dt - dr >= DEPTH_GAP),
            _ => None,
        }
    }

    /// The paper's geometric rule for "target `self` reference", on `(x, y, w, h)` boxes.
    ///
    /// Edges are summed in f64, so that `x + w` of two boxes compares exactly (an f32 sum
    /// rounds, and would decide ties at shared edges by rounding).
    pub fn rule_holds(self, t: &BoxXywh, r: &BoxXywh) -> bool {
        let [xt, yt, wt, ht] = t.map(f64::from);
        let [xr, yr, wr, hr] = r.map(f64::from);
        match self {
            Relation::RightOf => xt > xr && xt + wt > xr + wr,
            Relation::LeftOf => xt < xr && xt + wt < xr + wr,
            Relation::OnTopOf => xt > xr && xt + wt < xr + wr,
            Relation::AtBottomOf => xt < xr && xt + wt > xr + wr,
            Relation::InFrontOf => yt > yr && yt + ht > yr + hr,
            Relation::Behind => yt < yr && yt + ht < yr + hr,
        }
    }
}

/// The relation order written into weights files: `right_of,left_of,...`.
pub fn order_string() -> String {
    Relation::ALL.map(Relation::key).join(",")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn order_and_keys_round_trip() {
        for (i, r) in Relation::ALL.into_iter().enumerate() {
            assert_eq!(r.index(), i);
            assert_eq!(Relation::from_index(i), Some(r));
            assert_eq!(Relation::from_key(r.key()), Some(r));
        }
        assert_eq!(Relation::from_index(6), None);
        assert_eq!(Relation::from_key("near"), None);
        assert_eq!(
            order_string(),
            "right_of,left_of,on_top_of,at_bottom_of,in_front_of,behind"
        );
    }

    #[test]
    fn rules_follow_the_paper() {
        let small_left = [0.1, 0.4, 0.1, 0.1];
        let big = [0.3, 0.2, 0.4, 0.5];
        let inside = [0.4, 0.1, 0.1, 0.1];
        assert!(Relation::LeftOf.rule_holds(&small_left, &big));
        assert!(!Relation::RightOf.rule_holds(&small_left, &big));
        assert!(Relation::RightOf.rule_holds(&big, &small_left));
        assert!(Relation::OnTopOf.rule_holds(&inside, &big));
        assert!(Relation::AtBottomOf.rule_holds(&big, &inside));
        // y grows downwards: a box lower in the image is in front.
        assert!(Relation::InFrontOf.rule_holds(&small_left, &inside));
        assert!(Relation::Behind.rule_holds(&inside, &small_left));
        // identical boxes satisfy no strict rule
        for r in Relation::ALL {
            assert!(!r.rule_holds(&big, &big));
        }
    }

    #[test]
    fn the_facing_frame_swaps_both_axes_and_is_its_own_inverse() {
        use Relation::*;
        let facing: Vec<Relation> = Relation::ALL.map(|r| r.in_frame(Frame::Facing)).to_vec();
        assert_eq!(
            facing,
            vec![LeftOf, RightOf, OnTopOf, AtBottomOf, Behind, InFrontOf]
        );
        for r in Relation::ALL {
            assert_eq!(r.in_frame(Frame::Facing).in_frame(Frame::Facing), r);
            assert_eq!(r.in_frame(Frame::Camera), r);
        }
        assert_eq!(Frame::parse("facing"), Some(Frame::Facing));
        assert_eq!(Frame::parse("listener"), None);
    }

    #[test]
    fn depth_decides_front_and_behind_only_with_lateral_overlap() {
        let a = [0.30, 0.60, 0.2, 0.2];
        let b = [0.35, 0.20, 0.2, 0.2];
        let beside = [0.70, 0.20, 0.2, 0.2];
        // a is lower in the image (the 2D proxy says in front), but 0.5 m farther: behind.
        assert!(Relation::InFrontOf.rule_holds(&a, &b));
        assert_eq!(
            Relation::Behind.depth_rule_holds(&a, &b, 1.5, 1.0),
            Some(true)
        );
        assert_eq!(
            Relation::InFrontOf.depth_rule_holds(&a, &b, 1.5, 1.0),
            Some(false)
        );
        // Less than DEPTH_GAP apart: neither.
        assert_eq!(
            Relation::Behind.depth_rule_holds(&a, &b, 1.05, 1.0),
            Some(false)
        );
        // Side by side: depth alone does not make one in front of the other.
        assert_eq!(
            Relation::InFrontOf.depth_rule_holds(&a, &beside, 0.5, 1.5),
            Some(false)
        );
        assert_eq!(Relation::LeftOf.depth_rule_holds(&a, &b, 0.5, 1.5), None);
    }

    #[test]
    fn mirroring_swaps_only_left_and_right() {
        assert_eq!(Relation::LeftOf.mirrored(), Relation::RightOf);
        assert_eq!(Relation::RightOf.mirrored(), Relation::LeftOf);
        for r in [
            Relation::OnTopOf,
            Relation::AtBottomOf,
            Relation::InFrontOf,
            Relation::Behind,
        ] {
            assert_eq!(r.mirrored(), r);
        }
    }
}
