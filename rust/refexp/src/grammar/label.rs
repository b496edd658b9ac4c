//! Class labels: the one rule that decides which labels name the same class, shared by the
//! scene (grouping), the words (saying) and the listener (parsing).
//!
//! * The **display form** is what is said: underscores become spaces, runs of white space fold
//!   into one, the ends are trimmed; the user's spelling is kept otherwise (`"Coffee_Mug"`
//!   reads "Coffee Mug").
//! * The **key** decides the class: the display form, Unicode case-folded (full folding, as
//!   Python's `str.casefold`: "Straße" and "STRASSE" are one class) and in composed form
//!   (NFC), so "Cup", "cup" and " CUP " are one class, and "é" typed as one code point or as
//!   "e" plus a combining accent is one letter.

use std::borrow::Cow;
use std::sync::Arc;

use unicode_normalization::UnicodeNormalization;

/// A label in the forms a scene keeps: the text as given, its display form and its key. It is
/// made once per text and shared: a scene built from labels made before
/// ([`crate::scene::Scene::from_labels`]) puts no text in either form again, and keeps each
/// form by reference (a clone is three reference counts, not three strings).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Label {
    given: Arc<str>,
    shown: Arc<str>,
    key: Arc<str>,
}

impl Label {
    /// The label of `text`; a form equal to the one before it is the same string.
    pub fn new(text: &str) -> Label {
        let given: Arc<str> = Arc::from(text);
        let shown: Arc<str> = match display_form(text) {
            Cow::Borrowed(_) => Arc::clone(&given),
            Cow::Owned(s) => Arc::from(s),
        };
        let key: Arc<str> = match key(&shown) {
            Cow::Borrowed(_) => Arc::clone(&shown),
            Cow::Owned(k) => Arc::from(k),
        };
        Label { given, shown, key }
    }

    /// The text as given.
    pub fn given(&self) -> &str {
        &self.given
    }

    /// The display form: the words said.
    pub fn shown(&self) -> &Arc<str> {
        &self.shown
    }

    /// The key: the class.
    pub fn key(&self) -> &Arc<str> {
        &self.key
    }
}

/// Whether `label` is already in display form (no underscores, no runs or other kinds of
/// white space, no white space at the ends).
fn is_display_form(label: &str) -> bool {
    if label.is_ascii() {
        // One pass: the ASCII white space `char::is_whitespace` knows is 0x09-0x0D and ' '.
        let b = label.as_bytes();
        let mut prev = b' ';
        for &c in b {
            if c == b'_' || (0x09..=0x0d).contains(&c) || (c == b' ' && prev == b' ') {
                return false;
            }
            prev = c;
        }
        return b.last() != Some(&b' ');
    }
    is_display_form_by_chars(label)
}

/// [`is_display_form`] by its definition, a character at a time (any label).
fn is_display_form_by_chars(label: &str) -> bool {
    !label.starts_with(' ')
        && !label.ends_with(' ')
        && !label.contains("  ")
        && !label
            .chars()
            .any(|c| c == '_' || (c.is_whitespace() && c != ' '))
}

/// The words said for `label` (see the module docs); borrowed when nothing changes.
pub fn display_form(label: &str) -> Cow<'_, str> {
    if is_display_form(label) {
        Cow::Borrowed(label)
    } else {
        Cow::Owned(
            label
                .split(|c: char| c == '_' || c.is_whitespace())
                .filter(|w| !w.is_empty())
                .collect::<Vec<_>>()
                .join(" "),
        )
    }
}

/// [`display_form`], owned.
pub fn display_label(label: &str) -> String {
    display_form(label).into_owned()
}

/// The class key of `label` (see the module docs); borrowed when the label is already
/// lower-case ASCII in display form (the usual detector label: no work, no allocation).
pub fn key(label: &str) -> Cow<'_, str> {
    let shown = display_form(label);
    if shown
        .bytes()
        .all(|b| b.is_ascii() && !b.is_ascii_uppercase())
    {
        return shown;
    }
    let folded = caseless::default_case_fold_str(&shown.nfd().collect::<String>());
    Cow::Owned(folded.nfc().collect())
}

/// Text normalised as labels are, so that a label's key can be found in it: the whole text
/// case-folded and composed, white space (and underscores) folded into single spaces.
pub fn normalise_text(text: &str) -> String {
    key(text).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_keeps_the_spelling_and_folds_white_space() {
        assert_eq!(display_label("sports_ball"), "sports ball");
        assert_eq!(display_label("  Coffee \t Mug "), "Coffee Mug");
        assert!(matches!(display_form("cup"), Cow::Borrowed(_)));
    }

    #[test]
    fn the_ascii_pass_agrees_with_the_definition() {
        let alphabet = [
            'a', ' ', '_', '\t', '\u{b}', '\u{c}', '\r', '\n', '\u{1c}', 'Z',
        ];
        let mut all = vec![String::new()];
        for _ in 0..4 {
            let longer: Vec<String> = all
                .iter()
                .flat_map(|s| alphabet.iter().map(move |c| format!("{s}{c}")))
                .collect();
            all.extend(longer);
            all.dedup();
        }
        for l in &all {
            assert_eq!(is_display_form(l), is_display_form_by_chars(l), "{l:?}");
        }
    }

    #[test]
    fn a_label_holds_both_forms_and_shares_equal_ones() {
        let l = Label::new(" Coffee_Mug ");
        assert_eq!(
            (l.given(), &**l.shown(), &**l.key()),
            (" Coffee_Mug ", "Coffee Mug", &*key("Coffee Mug"))
        );
        let cup = Label::new("cup");
        assert!(Arc::ptr_eq(cup.shown(), cup.key()));
        assert_eq!(&**cup.key(), "cup");
        let upper = Label::new("Cup");
        assert_eq!(&**upper.shown(), "Cup");
        assert_eq!(upper.key(), cup.key());
    }

    #[test]
    fn keys_fold_case_and_unicode_forms() {
        assert_eq!(key("Cup"), key("cup"));
        assert_eq!(key(" CUP "), "cup");
        assert_eq!(key("Straße"), key("STRASSE"));
        assert_eq!(key("Çay"), key("çay"));
        // "é" as one code point and as "e" + U+0301.
        assert_eq!(key("Caf\u{e9}"), key("cafe\u{301}"));
        assert_eq!(key("ΣΟΦΙΑ"), key("σοφια"));
        assert_ne!(key("cup"), key("cups"));
        assert!(matches!(key("wine glass"), Cow::Borrowed(_)));
        assert_eq!(
            normalise_text("The  Cup_on the LEFT"),
            "the cup on the left"
        );
    }
}
