//! The result of a description and its words: "the <target> <phrase> the <reference>".

use crate::relation::Relation;
use crate::scene::Scene;

/// Which algorithm produced an expression.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    /// The paper's RPN + RIN method with ambiguity elimination.
    Learned,
    /// Kunze et al.'s relative referring expression generation (the baseline).
    Krreg,
}

impl Method {
    /// The name used in the API.
    pub fn name(self) -> &'static str {
        match self {
            Method::Learned => "learned",
            Method::Krreg => "krreg",
        }
    }

    /// Parses [`Method::name`].
    pub fn parse(s: &str) -> Option<Method> {
        match s {
            "learned" => Some(Method::Learned),
            "krreg" => Some(Method::Krreg),
            _ => None,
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
    /// The reference object, when a relation is said.
    pub reference: Option<usize>,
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
            relations,
            reference: Some(reference),
            presence: Some(presence),
            informativeness,
            unique,
            found: true,
            method,
            text,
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
