//! The settings of a call: the method, and how its words are checked and said. Validated
//! once, with errors that name the setting.

use crate::error::{input_err, Result};
use crate::relation::Frame;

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

/// Whose point of view the words take.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct View {
    /// The frame left / right and in front of / behind are said in.
    pub frame: Frame,
    /// Positions name the listener's sides: "the cup on your left".
    pub personal: bool,
}

/// Distance scale of the soft listener, in normalised image units.
pub const DEFAULT_SIGMA: f32 = 0.3;
/// Smallest lead the checked speaker requires of the soft listener (see the README's
/// measurements).
pub const DEFAULT_CHECK_MARGIN: f32 = 0.2;

/// Settings of the methods.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// A relation is present when its RPN probability is strictly above this (the paper: 0.5).
    pub threshold: f32,
    /// The soft listener's distance scale (checked method).
    pub sigma: f32,
    /// The lead the checked speaker requires of the soft listener.
    pub margin: f32,
    /// The point of view of the words (applied when they are said, after selection: the
    /// choice is the same from every view).
    pub view: View,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            threshold: 0.5,
            sigma: DEFAULT_SIGMA,
            margin: DEFAULT_CHECK_MARGIN,
            view: View::default(),
        }
    }
}

impl Options {
    /// Options with a checked threshold (and the default listener settings).
    pub fn new(threshold: f32) -> Result<Options> {
        if !(threshold.is_finite() && (0.0..1.0).contains(&threshold)) {
            return Err(input_err!(
                "threshold must be a number in [0, 1), got {threshold}"
            ));
        }
        Ok(Options {
            threshold,
            ..Options::default()
        })
    }

    /// The checked speaker's listener settings, checked.
    pub fn with_listener(self, sigma: f32, margin: f32) -> Result<Options> {
        if !(sigma.is_finite() && sigma > 0.0 && (0.0..1.0).contains(&margin)) {
            return Err(input_err!(
                "sigma must be > 0 and margin in [0, 1), got {sigma}, {margin}"
            ));
        }
        Ok(Options {
            sigma,
            margin,
            ..self
        })
    }

    /// The options with words said from `view`.
    pub fn with_view(self, view: View) -> Options {
        Options { view, ..self }
    }
}

