//! The settings of a call: the method, and how its words are checked and said. Validated
//! once, with errors that name the setting.

use crate::error::{input_err, Result};
pub use crate::grammar::View;

/// Which algorithm produced an expression.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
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

/// Distance scale of the soft listener, in normalised image units.
pub const DEFAULT_SIGMA: f32 = 0.3;
/// The lead the checked speaker requires of the soft listener, by default (see the README's
/// measurements).
pub const DEFAULT_MIN_LEAD: f32 = 0.2;
/// The lead a listener (`refexp.resolve`) requires for a clear answer, by default.
pub const DEFAULT_LISTEN_LEAD: f32 = 0.1;
/// RPN's presence threshold T, by default (the paper's).
pub const DEFAULT_THRESHOLD: f32 = 0.5;

/// The settings of a call, validated by [`Options::checked`] (every constructor in the
/// bindings goes through it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// Which speaker chooses the words.
    pub method: Method,
    /// A relation is present when its RPN probability is strictly above this (the paper: 0.5).
    pub threshold: f32,
    /// The soft listener's distance scale (normalised image units).
    pub sigma: f32,
    /// The lead `(best - second) / best` that counts as clear: the checked speaker's words
    /// must win the soft listener by it; a listener answers when the best wins by it.
    pub min_lead: f32,
    /// The point of view of the words (applied when they are said, after selection: the
    /// choice is the same from every view).
    pub view: View,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            method: Method::Checked,
            threshold: DEFAULT_THRESHOLD,
            sigma: DEFAULT_SIGMA,
            min_lead: DEFAULT_MIN_LEAD,
            view: View::default(),
        }
    }
}

impl Options {
    /// The options, when every setting is in its range; the error names the setting.
    pub fn checked(self) -> Result<Options> {
        let Options {
            threshold,
            sigma,
            min_lead,
            ..
        } = self;
        if !(threshold.is_finite() && (0.0..1.0).contains(&threshold)) {
            return Err(input_err!(
                "threshold must be a number in [0, 1), got {threshold}"
            ));
        }
        if !(sigma.is_finite() && sigma > 0.0) {
            return Err(input_err!(
                "sigma must be a positive number (normalised image units), got {sigma}"
            ));
        }
        if !(min_lead.is_finite() && (0.0..1.0).contains(&min_lead)) {
            return Err(input_err!(
                "min_lead must be a number in [0, 1), got {min_lead}"
            ));
        }
        Ok(self)
    }

    /// The options with words said from `view`.
    pub fn with_view(self, view: View) -> Options {
        Options { view, ..self }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_bad_setting_is_named() {
        assert!(Options::default().checked().is_ok());
        let bad = |o: Options, name: &str| match o.checked() {
            Err(crate::Error::Input(m)) => assert!(m.starts_with(name), "{m}"),
            other => panic!("{other:?}"),
        };
        let d = Options::default();
        bad(
            Options {
                threshold: 1.0,
                ..d
            },
            "threshold",
        );
        bad(Options { sigma: 0.0, ..d }, "sigma");
        bad(
            Options {
                sigma: f32::NAN,
                ..d
            },
            "sigma",
        );
        bad(
            Options {
                min_lead: -0.1,
                ..d
            },
            "min_lead",
        );
        assert_eq!(Method::parse("krreg"), Some(Method::Krreg));
        assert_eq!(Method::parse("nope"), None);
    }
}
