//! The result of a description: the words ([`crate::grammar::render`]) and their parts.

use crate::grammar::render::{self, Parts};
use crate::grammar::{Form, Landmark, Person, Phrase, Position, Qualifier, Style, View};
use crate::options::Method;
use crate::relation::Relation;
use crate::scene::Scene;

/// Why a stateful speaker's words for an object are what they are (see [`crate::speaker`]).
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
    /// How the position is said ("the left cup" or "the cup on the left").
    pub style: Style,
    /// For each reference, the position that makes it clear when its class has several
    /// objects ("the left banana"), in the frame of [`Expression::view`].
    pub qualifiers: Vec<Option<(Position, Style)>>,
    /// For [`Form::ToYou`]: nearest to the listener (true) or farthest (false).
    pub nearest: Option<bool>,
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
    /// `the <label>` alone.
    pub fn bare(scene: &Scene, target: usize, unique: bool, method: Method) -> Expression {
        let mut e = Expression {
            unique,
            found: true,
            ..Expression::none(target, method)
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
            style: Style::Trailing,
            qualifiers: Vec::new(),
            nearest: None,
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

    /// `the <target> <phrase> [and <phrase>] the <reference>`.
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

    /// `the <target> on the left`, `the second <target> from the top`.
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

    /// What the words say, as a listener hears them (class keys from `scene`): the phrase the
    /// listeners check, in the expression's own frame and layout.
    pub fn phrase(&self, scene: &Scene) -> Phrase {
        Phrase::of(
            scene.class_key(scene.class(self.target)),
            self.qualifiers_said(scene),
        )
    }

    /// What the words say of the target besides its class: the qualifiers of
    /// [`Expression::phrase`].
    pub fn qualifiers_said(&self, scene: &Scene) -> Vec<Qualifier> {
        let key = |o: usize| scene.class_key(scene.class(o)).to_string();
        let reference = |k: usize| {
            let v = self.references[k];
            let q = match self.qualifiers.get(k).copied().flatten() {
                None => Vec::new(),
                Some((p, Style::Middle)) => vec![Qualifier::Middle(p.axis)],
                Some((p, _)) => vec![Qualifier::Position(p, None)],
            };
            Box::new(Phrase::of(&key(v), q))
        };
        // One qualifier but for words of several relations to several references.
        let mut qualifiers = Vec::with_capacity(self.relations.len().max(1));
        match (self.form, self.position) {
            (Form::Position, Some(p)) => qualifiers.push(match self.style {
                Style::Middle => Qualifier::Middle(p.axis),
                _ => {
                    let personal = self.view.personal && p.axis == crate::grammar::Axis::X;
                    Qualifier::Position(p, personal.then_some(Person::Addressee))
                }
            }),
            (Form::NextTo, _) if !self.references.is_empty() => {
                qualifiers.push(Qualifier::Nearest(Landmark::Object(reference(0))));
            }
            (Form::Between, _) if self.references.len() >= 2 => {
                qualifiers.push(Qualifier::Between(reference(0), reference(1)));
            }
            (Form::ToYou, _) => {
                let l = Landmark::Person(Person::Addressee);
                qualifiers.push(match self.nearest {
                    Some(false) => Qualifier::Farthest(l),
                    _ => Qualifier::Nearest(l),
                });
            }
            _ if self.references.len() == 1 && !self.relations.is_empty() => {
                qualifiers.push(Qualifier::Relations {
                    relations: self.relations.clone(),
                    reference: reference(0),
                });
            }
            _ => {
                for (k, &r) in self
                    .relations
                    .iter()
                    .enumerate()
                    .take(self.references.len())
                {
                    qualifiers.push(Qualifier::Relations {
                        relations: vec![r],
                        reference: reference(k),
                    });
                }
            }
        }
        qualifiers
    }

    /// The words rebuilt from the parts.
    pub fn rendered(mut self, scene: &Scene) -> Expression {
        self.text = self.render(scene);
        self
    }

    /// The same expression said from `view` (the relations and positions of an expression
    /// are the camera's until then): relations and sides are turned, "on top of" said as
    /// "behind" in the table layout, and the words rebuilt. The frame turns back and forth
    /// (each turn is its own inverse); the layout's words, once said, stay.
    pub fn seen_from(mut self, scene: &Scene, view: View) -> Expression {
        if view == self.view || !self.found {
            self.view = view;
            return self;
        }
        let (old, layout) = (self.view, view.layout);
        // Back to the camera's frame, then into the new one.
        let turn = |r: Relation| layout.said(r.in_frame(old.frame)).in_frame(view.frame);
        self.relations = self.relations.iter().map(|&r| turn(r)).collect();
        let place = |p: Position| {
            p.in_frame(old.frame, old.layout)
                .in_frame(view.frame, view.layout)
        };
        self.position = self.position.map(place);
        for q in self.qualifiers.iter_mut().flatten() {
            q.0 = place(q.0);
        }
        // "nearest to you": across the table, the nearest to the listener is the farthest from
        // the camera.
        if old.frame != view.frame {
            self.nearest = self.nearest.map(|n| !n);
        }
        self.view = view;
        self.text = self.render(scene);
        self
    }

    /// The words of the expression's parts ([`crate::grammar::render`]).
    fn render(&self, scene: &Scene) -> String {
        if !self.found {
            return String::new();
        }
        render::words(scene, &self.parts(), self.view)
    }

    /// How many words [`Expression::rendered`] gives it, counted without making them (0
    /// when nothing is found).
    pub fn word_count(&self, scene: &Scene) -> usize {
        if !self.found {
            return 0;
        }
        render::word_count(scene, &self.parts(), self.view)
    }

    fn parts(&self) -> Parts<'_> {
        Parts {
            target: self.target,
            form: self.form,
            position: self.position,
            style: self.style,
            relations: &self.relations,
            references: &self.references,
            qualifiers: &self.qualifiers,
            nearest: self.nearest,
        }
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
            ..View::default()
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
            ..View::default()
        };
        assert_eq!(
            p.seen_from(&s, mine).text,
            "the second sports ball from your right"
        );
        assert_eq!(Method::parse("krreg"), Some(Method::Krreg));
        assert_eq!(Method::parse("nope"), None);
    }
}
