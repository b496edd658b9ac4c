//! refexp: unambiguous spatial referring expressions for robots.
//!
//! Implements Doğan, Kalkan & Leite, "Learning to Generate Unambiguous Spatial Referring
//! Expressions for Real-World Environments" (IROS 2019) and, as its baseline, KRREG
//! (Kunze et al. 2017). The pipeline is scene → pair features → networks → selection → words:
//!
//! Modules, from the bottom (the vocabulary every other module uses) to the top:
//!
//! * [`error`], [`geom`] (boxes, formats, IoU), [`relation`] (the six relations, their words
//!   and the paper's rules), [`grammar`] (forms, positions, labels, the words), [`options`];
//! * [`scene`]: validated boxes and labels, encoded as the networks expect;
//! * [`expression`]: the result of a description;
//! * [`nets`]: the RPN and RIN networks, their weights and batched kernels;
//! * [`listen`]: the listeners, shared by the checked speaker and `refexp.resolve`;
//! * [`speak`]: the learned method, KRREG and the checked speaker;
//! * [`speaker`]: the stateful speaker for a stream of frames;
//! * [`io`] (bounded reads, scene files, COCO) and [`annotate`] (datasets, as Arrow columns);
//! * [`parallel`]: refexp's thread pool.
//!
//! Nothing here knows Python; the bindings are the `refexp-py` crate.

pub mod annotate;
pub mod error;
pub mod expression;
pub mod geom;
pub mod grammar;
pub mod io;
pub mod listen;
pub mod nets;
pub mod options;
pub mod parallel;
pub mod relation;
pub mod scene;
pub mod speak;
pub mod speaker;

pub use error::{Error, Result};
pub use expression::Expression;
pub use geom::BoxFormat;
pub use nets::model::Model;
pub use options::{Method, Options};
pub use relation::Relation;
pub use scene::Scene;

/// The most box pairs one call may evaluate (each through RPN, and the listeners' tables):
/// describing object `t` needs (objects of its class) x (N - 1) pairs, `describe_all`
/// N x (N - 1). A call that needs more is refused at once with an [`Error::Input`] that says
/// so, rather than run for seconds and gigabytes (a one-class scene of 1,415 objects, or
/// `describe_all` on one). Two million pairs are about 0.3 s and 100 MB of work.
pub const MAX_PAIRS: usize = 2_000_000;

/// Refuses a call whose work exceeds [`MAX_PAIRS`]: `target` for `describe`, None for
/// `describe_all`.
pub fn check_budget(scene: &Scene, target: Option<usize>) -> Result<()> {
    let n = scene.len();
    let subjects = match target {
        Some(t) => scene.members(scene.class(t)).len(),
        None => n,
    };
    let pairs = subjects.saturating_mul(n - 1);
    if pairs <= MAX_PAIRS {
        return Ok(());
    }
    // The message is made only for a call refused.
    let what = match target {
        Some(t) => format!(
            "describing object {t} ({subjects} objects of its class x {} others)",
            n - 1
        ),
        None => format!("describing all {n} objects ({n} x {})", n - 1),
    };
    Err(error::input_err!(
        "{what} needs {pairs} box pairs, more than refexp's budget of {MAX_PAIRS} per call \
         (refexp.MAX_PAIRS): pass fewer objects (e.g. those near the target)"
    ))
}

/// Describes `target` in `scene` with `opts.method`, in the camera's frame.
pub fn describe_in_camera_frame(
    model: &Model,
    scene: &Scene,
    target: usize,
    opts: &Options,
) -> Result<Expression> {
    scene.check_target(target)?;
    check_budget(scene, Some(target))?;
    match opts.method {
        Method::Learned => speak::learned::describe(model, scene, target, opts),
        Method::Krreg => speak::krreg::describe(model, scene, target, opts),
        Method::Checked => speak::checked::describe(model, scene, target, opts),
    }
}

/// Describes `target` in `scene` with `opts.method`, said from `opts.view`.
pub fn describe(model: &Model, scene: &Scene, target: usize, opts: &Options) -> Result<Expression> {
    describe_in_camera_frame(model, scene, target, opts).map(|e| e.seen_from(scene, opts.view))
}

/// Describes `target` of each `(scene, target)`, spread over refexp's thread pool when
/// parallelism is on (see [`parallel`]); result `k` is `describe` of item `k`.
pub fn describe_batch(
    model: &Model,
    items: &[(Scene, usize)],
    opts: &Options,
) -> Vec<Result<Expression>> {
    use rayon::prelude::*;
    let one = |(scene, t): &(Scene, usize)| describe(model, scene, *t, opts);
    if parallel::enabled() && items.len() > 1 {
        parallel::install(|| items.par_iter().map(one).collect())
    } else {
        items.iter().map(one).collect()
    }
}

/// Describes every object of `scene` with `opts.method` (refused beyond [`MAX_PAIRS`]).
pub fn describe_all(model: &Model, scene: &Scene, opts: &Options) -> Result<Vec<Expression>> {
    check_budget(scene, None)?;
    let all = match opts.method {
        Method::Learned => speak::learned::describe_all(model, scene, opts),
        Method::Checked => speak::checked::describe_all(model, scene, opts),
        Method::Krreg => (0..scene.len())
            .map(|t| {
                speak::krreg::describe(model, scene, t, opts)
                    .unwrap_or_else(|_| Expression::none(t, Method::Krreg))
            })
            .collect(),
    };
    Ok(all
        .into_iter()
        .map(|e| e.seen_from(scene, opts.view))
        .collect())
}
