//! The words of an expression's parts: the one place they are put together.
//!
//! * type: "the <label>";
//! * one reference: "the <label> <phrase> [and <phrase>] the <reference>";
//! * several: "the <label> <phrase1> the <ref1> and <phrase2> the <ref2>";
//! * position: "the <label> on the left", "the second <label> from the top".

use super::{Form, Position};
use crate::relation::Relation;

/// Where the words find each object's label (the scene implements it).
pub trait Labels {
    /// Object `i`'s label as said.
    fn label(&self, i: usize) -> &str;
}

/// The words for `target` with these parts; `personal` names the listener's sides.
pub fn words(
    labels: &impl Labels,
    target: usize,
    form: Form,
    position: Option<Position>,
    relations: &[Relation],
    references: &[usize],
    personal: bool,
) -> String {
    let label = labels.label(target);
    if let (Form::Position, Some(p)) = (form, position) {
        let side = p.words_for(personal);
        return match p.ordinal() {
            Some(nth) => format!("the {nth} {label} {side}"),
            None => format!("the {label} {side}"),
        };
    }
    match references {
        [] => format!("the {label}"),
        // KRREG's "behind and to the left of the book": several relations, one reference.
        [v] => {
            let phrase: Vec<&str> = relations.iter().map(|r| r.phrase()).collect();
            format!(
                "the {label} {} the {}",
                phrase.join(" and "),
                labels.label(*v)
            )
        }
        refs => {
            let said: Vec<String> = relations
                .iter()
                .zip(refs)
                .map(|(r, &v)| format!("{} the {}", r.phrase(), labels.label(v)))
                .collect();
            format!("the {label} {}", said.join(" and "))
        }
    }
}
