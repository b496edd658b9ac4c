//! The result of a description: the words ([`crate::grammar::render`]) and their parts.

use crate::grammar::{render, Form, Position};
use crate::options::{Method, View};
use crate::relation::Relation;
use crate::scene::Scene;

/// Why a stateful speaker's words for an object are what they are (see [`crate::stream`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Continuity {
    /// The object's first words.
    New,
    /// The same words as for the previous frame.
    Kept,
    /// New words: the previous ones became wrong or too unclear.
    Replaced,
    /// New words: a much better expression held for several frames.
    Improved,
}

impl Continuity {
    /// The name used in the API.
    pub fn name(self) -> &'static str {
        match self {
            Continuity::New => "new",
            Continuity::Kept => "kept",
            Continuity::Replaced => "replaced",
            Continuity::Improved => "improved",
        }
    }

    /// Parses [`Continuity::name`].
    pub fn parse(s: &str) -> Option<Continuity> {
        use Continuity::*;
        [New, Kept, Replaced, Improved]
            .into_iter()
            .find(|c| c.name() == s)
    }
}

/// A referring expression for one target.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Expression {
    /// The object described.
    pub target: usize,
    /// The relations said, usually one (KRREG may combine several); empty for a bare "the cup".
    /// In the frame of [`Expression::view`].
    pub relations: Vec<Relation>,
    /// The reference object, when a relation is said (the first one).
    pub reference: Option<usize>,
    /// Every reference said: one per clause ("... the book and behind the plate": two).
    pub references: Vec<usize>,
    /// The position said, for [`Form::Position`] (in the frame of [`Expression::view`]).
    pub position: Option<Position>,
    /// The shape of the words.
    pub form: Form,
    /// The soft listener's lead, `(best - second) / best`, of the words (checked method).
    pub lead: Option<f32>,
    /// RPN presence p of the relation (KRREG with several relations: the smallest).
    pub presence: Option<f32>,
    /// RIN informativeness c of the relation (learned method only).
    pub informativeness: Option<f32>,
    /// True when no object of the target's class fits the expression as well (per the method).
    pub unique: bool,
    /// False when the method produced no expression at all (KRREG can be silent).
    pub found: bool,
    /// The method.
    pub method: Method,
    /// The point of view of the words.
    pub view: View,
    /// From a stateful speaker: whether the words were kept; None from a stateless call.
    pub continuity: Option<Continuity>,
    /// The words.
    pub text: String,
}

impl Expression {
    /// "the <label>" alone.
    pub fn bare(scene: &Scene, target: usize, unique: bool, method: Method) -> Expression {
        let mut e = Expression {
            target,
            relations: Vec::new(),
            reference: None,
            references: Vec::new(),
            position: None,
            form: Form::Type,
            lead: None,
            presence: None,
            informativeness: None,
            unique,
            found: true,
            method,
            view: View::default(),
            continuity: None,
            text: String::new(),
        };
        e.text = e.render(scene);
        e
    }

    /// No expression (KRREG found no distinctive relation).
    pub fn none(target: usize, method: Method) -> Expression {
        Expression {
            target,
            relations: Vec::new(),
            reference: None,
            references: Vec::new(),
            position: None,
            form: Form::Type,
            lead: None,
            presence: None,
            informativeness: None,
            unique: false,
            found: false,
            method,
            view: View::default(),
            continuity: None,
            text: String::new(),
        }
    }

    /// "the <target> <phrase> [and <phrase>] the <reference>".
    #[allow(clippy::too_many_arguments)]
    pub fn relational(
        scene: &Scene,
        target: usize,
        relations: Vec<Relation>,
        reference: usize,
        presence: f32,
        informativeness: Option<f32>,
        unique: bool,
        method: Method,
    ) -> Expression {
        let mut e = Expression {
            form: if relations.len() > 1 {
                Form::Relations
            } else {
                Form::Relation
            },
            relations,
            reference: Some(reference),
            references: vec![reference],
            presence: Some(presence),
            informativeness,
            ..Expression::bare(scene, target, unique, method)
        };
        e.text = e.render(scene);
        e
    }

    /// "the <target> <phrase1> the <reference1> and <phrase2> the <reference2>".
    pub fn clauses(
        scene: &Scene,
        target: usize,
        clauses: &[(Relation, usize)],
        presence: f32,
        informativeness: Option<f32>,
        method: Method,
    ) -> Expression {
        let mut e = Expression {
            relations: clauses.iter().map(|c| c.0).collect(),
            reference: clauses.first().map(|c| c.1),
            references: clauses.iter().map(|c| c.1).collect(),
            form: if clauses.len() > 1 {
                Form::Relations
            } else {
                Form::Relation
            },
            presence: Some(presence),
            informativeness,
            ..Expression::bare(scene, target, false, method)
        };
        e.text = e.render(scene);
        e
    }

    /// "the <target> on the left", "the second <target> from the top".
    pub fn position(
        scene: &Scene,
        target: usize,
        position: Position,
        method: Method,
    ) -> Expression {
        let mut e = Expression {
            position: Some(position),
            form: Form::Position,
            ..Expression::bare(scene, target, false, method)
        };
        e.text = e.render(scene);
        e
    }

    /// The first (main) relation, if any.
    pub fn relation(&self) -> Option<Relation> {
        self.relations.first().copied()
    }

    /// The same expression said from `view` (the relations and position of an expression
    /// are the camera's until then): relations and sides are turned, the words rebuilt.
    pub fn seen_from(mut self, scene: &Scene, view: View) -> Expression {
        if view == self.view || !self.found {
            self.view = view;
            return self;
        }
        // Back to the camera's frame, then into the new one (each map is its own inverse).
        let turn = |r: Relation| r.in_frame(self.view.frame).in_frame(view.frame);
        self.relations = self.relations.iter().map(|&r| turn(r)).collect();
        self.position = self
            .position
            .map(|p| p.in_frame(self.view.frame).in_frame(view.frame));
        self.view = view;
        self.text = self.render(scene);
        self
    }

    /// The words of the expression's parts ([`crate::grammar::render`]).
    fn render(&self, scene: &Scene) -> String {
        if !self.found {
            return String::new();
        }
        render::words(
            scene,
            self.target,
            self.form,
            self.position,
            &self.relations,
            &self.references,
            self.view.personal,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::BoxFormat;
    use crate::relation::Frame;

    #[test]
    fn words() {
        let s = Scene::new(
            &[[0.1, 0.1, 0.1, 0.1], [0.5, 0.1, 0.1, 0.1]],
            BoxFormat::Xywh,
            None,
            &["sports_ball", "cup"],
        )
        .unwrap();
        let e = Expression::relational(
            &s,
            0,
            vec![Relation::LeftOf],
            1,
            0.9,
            Some(0.8),
            true,
            Method::Learned,
        );
        assert_eq!(e.text, "the sports ball to the left of the cup");
        let k = Expression::relational(
            &s,
            1,
            vec![Relation::Behind, Relation::RightOf],
            0,
            0.6,
            None,
            true,
            Method::Krreg,
        );
        assert_eq!(k.text, "the cup behind and to the right of the sports ball");
        assert_eq!(
            Expression::bare(&s, 1, true, Method::Learned).text,
            "the cup"
        );
        assert!(!Expression::none(0, Method::Krreg).found);
        // Facing the camera: left and right swap, and the words follow.
        let facing = View {
            frame: Frame::Facing,
            personal: false,
        };
        let f = e.clone().seen_from(&s, facing);
        assert_eq!(f.text, "the sports ball to the right of the cup");
        assert_eq!(f.clone().seen_from(&s, View::default()), e);
        let p = Expression::position(
            &s,
            0,
            Position {
                axis: crate::grammar::Axis::X,
                from_end: false,
                rank: 1,
            },
            Method::Checked,
        );
        assert_eq!(p.text, "the second sports ball from the left");
        let mine = View {
            frame: Frame::Facing,
            personal: true,
        };
        assert_eq!(
            p.seen_from(&s, mine).text,
            "the second sports ball from your right"
        );
        assert_eq!(Method::parse("krreg"), Some(Method::Krreg));
        assert_eq!(Method::parse("nope"), None);
    }
}
