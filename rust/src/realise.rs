//! The result of a description and its words: "the <target> <phrase> the <reference>".

use crate::listen::Position;
use crate::relation::Relation;
use crate::scene::Scene;

/// Which algorithm produced an expression.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    /// The paper's RPN + RIN method with ambiguity elimination.
    Learned,
    /// Kunze et al.'s relative referring expression generation (the baseline).
    Krreg,
    /// The speaker that checks its words with both listeners before saying them.
    Checked,
}

impl Method {
    /// The name used in the API.
    pub fn name(self) -> &'static str {
        match self {
            Method::Learned => "learned",
            Method::Krreg => "krreg",
            Method::Checked => "checked",
        }
    }

    /// Parses [`Method::name`].
    pub fn parse(s: &str) -> Option<Method> {
        match s {
            "learned" => Some(Method::Learned),
            "krreg" => Some(Method::Krreg),
            "checked" => Some(Method::Checked),
            _ => None,
        }
    }
}

/// The shape of an expression.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Form {
    /// "the cup"
    Type,
    /// "the cup to the left of the book"
    Relation,
    /// Two relations: "the cup to the left of the book and behind the plate" (KRREG:
    /// "the cup behind and to the left of the book").
    Relations,
    /// "the cup on the left", "the second cup from the top"
    Position,
}

impl Form {
    /// The name used in the API.
    pub fn name(self) -> &'static str {
        match self {
            Form::Type => "type",
            Form::Relation => "relation",
            Form::Relations => "relations",
            Form::Position => "position",
        }
    }
}

/// A referring expression for one target.
#[derive(Clone, Debug, PartialEq)]
pub struct Expression {
    /// The object described.
    pub target: usize,
    /// The relations said, usually one (KRREG may combine several); empty for a bare "the cup".
    pub relations: Vec<Relation>,
    /// The reference object, when a relation is said (the first one).
    pub reference: Option<usize>,
    /// Every reference said: one per clause ("... the book and behind the plate": two).
    pub references: Vec<usize>,
    /// The position said, for [`Form::Position`].
    pub position: Option<Position>,
    /// The shape of the words.
    pub form: Form,
    /// The soft listener's lead, `(best - second) / best`, of the words (checked method).
    pub margin: Option<f32>,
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
    /// The words.
    pub text: String,
}

impl Expression {
    /// "the <label>" alone.
    pub fn bare(scene: &Scene, target: usize, unique: bool, method: Method) -> Expression {
        Expression {
            target,
            relations: Vec::new(),
            reference: None,
            references: Vec::new(),
            position: None,
            form: Form::Type,
            margin: None,
            presence: None,
            informativeness: None,
            unique,
            found: true,
            method,
            text: format!("the {}", scene.label(target)),
        }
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
            margin: None,
            presence: None,
            informativeness: None,
            unique: false,
            found: false,
            method,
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
        let phrase = relations
            .iter()
            .map(|r| r.phrase())
            .collect::<Vec<_>>()
            .join(" and ");
        let text = format!(
            "the {} {} the {}",
            scene.label(target),
            phrase,
            scene.label(reference)
        );
        Expression {
            target,
            form: if relations.len() > 1 {
                Form::Relations
            } else {
                Form::Relation
            },
            relations,
            reference: Some(reference),
            references: vec![reference],
            position: None,
            margin: None,
            presence: Some(presence),
            informativeness,
            unique,
            found: true,
            method,
            text,
        }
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
        let words: Vec<String> = clauses
            .iter()
            .map(|&(r, v)| format!("{} the {}", r.phrase(), scene.label(v)))
            .collect();
        Expression {
            target,
            relations: clauses.iter().map(|c| c.0).collect(),
            reference: clauses.first().map(|c| c.1),
            references: clauses.iter().map(|c| c.1).collect(),
            position: None,
            form: if clauses.len() > 1 {
                Form::Relations
            } else {
                Form::Relation
            },
            margin: None,
            presence: Some(presence),
            informativeness,
            unique: false,
            found: true,
            method,
            text: format!("the {} {}", scene.label(target), words.join(" and ")),
        }
    }

    /// "the <target> on the left", "the second <target> from the top".
    pub fn position(
        scene: &Scene,
        target: usize,
        position: Position,
        method: Method,
    ) -> Expression {
        let label = scene.label(target);
        let text = match position.ordinal() {
            Some(nth) => format!("the {nth} {label} {}", position.words()),
            None => format!("the {label} {}", position.words()),
        };
        Expression {
            position: Some(position),
            form: Form::Position,
            text,
            ..Expression::bare(scene, target, false, method)
        }
    }

    /// The first (main) relation, if any.
    pub fn relation(&self) -> Option<Relation> {
        self.relations.first().copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::BoxFormat;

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
        assert_eq!(Method::parse("krreg"), Some(Method::Krreg));
        assert_eq!(Method::parse("nope"), None);
    }
}
