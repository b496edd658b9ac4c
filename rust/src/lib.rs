//! refexp: unambiguous spatial referring expressions for robots.
//!
//! Implements Doğan, Kalkan & Leite, "Learning to Generate Unambiguous Spatial Referring
//! Expressions for Real-World Environments" (IROS 2019) and, as its baseline, KRREG
//! (Kunze et al. 2017). The pipeline is scene → pair features → networks → selection → words:
//!
//! * [`scene`]: validated boxes and labels, encoded as the networks expect;
//! * [`relation`]: the six relations, their words and the paper's geometric rules;
//! * [`mlp`] and [`model`]: the RPN and RIN networks, loaded from safetensors;
//! * [`kernel`]: their batched evaluation, with the instruction set chosen at run time;
//! * [`select`]: the learned method, KRREG and the checked speaker;
//! * [`listen`]: the listeners, shared by the checked speaker and `refexp.resolve`;
//! * [`realise`]: the resulting [`realise::Expression`];
//! * [`stream`]: the stateful speaker for a stream of frames;
//! * [`scene_file`] and [`annotate`]: scene files, and annotating a dataset of them.
//!
//! Nothing here knows Python; the bindings live in `py.rs` behind the `python` feature.

pub mod annotate;
pub mod coco;
pub mod error;
pub mod io;
pub mod kernel;
pub mod label;
pub mod listen;
pub mod mlp;
pub mod model;
pub mod parallel;
pub mod realise;
pub mod relation;
pub mod scene;
pub mod scene_file;
pub mod select;
pub mod stream;

#[cfg(feature = "python")]
mod py;

pub use error::{Error, Result};
pub use model::Model;
pub use realise::{Expression, Method};
pub use relation::Relation;
pub use scene::{BoxFormat, Scene};
pub use select::Options;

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
    let (subjects, what) = match target {
        Some(t) => {
            let c = scene.class(t);
            let m = scene.classes().iter().filter(|&&k| k == c).count();
            (m, format!("describing object {t} ({m} objects of its class x {} others)", n - 1))
        }
        None => (n, format!("describing all {n} objects ({n} x {})", n - 1)),
    };
    let pairs = subjects.saturating_mul(n - 1);
    if pairs > MAX_PAIRS {
        return Err(error::input_err!(
            "{what} needs {pairs} box pairs, more than refexp's budget of {MAX_PAIRS} per call \
             (refexp.MAX_PAIRS): pass fewer objects (e.g. those near the target)"
        ));
    }
    Ok(())
}

/// Describes `target` in `scene` with `method`, in the camera's frame.
pub fn describe_in_camera_frame(
    model: &Model,
    scene: &Scene,
    target: usize,
    method: Method,
    opts: &Options,
) -> Result<Expression> {
    scene.check_target(target)?;
    check_budget(scene, Some(target))?;
    match method {
        Method::Learned => select::learned::describe(model, scene, target, opts),
        Method::Krreg => select::krreg::describe(model, scene, target, opts),
        Method::Checked => select::checked::describe(model, scene, target, opts),
    }
}

/// Describes `target` in `scene` with `method`, said from `opts.view`.
pub fn describe(
    model: &Model,
    scene: &Scene,
    target: usize,
    method: Method,
    opts: &Options,
) -> Result<Expression> {
    describe_in_camera_frame(model, scene, target, method, opts)
        .map(|e| e.seen_from(scene, opts.view))
}

/// Describes `target` of each `(scene, target)`, spread over refexp's thread pool when
/// parallelism is on (see [`parallel`]); result `k` is `describe` of item `k`.
pub fn describe_batch(
    model: &Model,
    items: &[(Scene, usize)],
    method: Method,
    opts: &Options,
) -> Vec<Result<Expression>> {
    use rayon::prelude::*;
    let one = |(scene, t): &(Scene, usize)| describe(model, scene, *t, method, opts);
    if parallel::enabled() && items.len() > 1 {
        parallel::install(|| items.par_iter().map(one).collect())
    } else {
        items.iter().map(one).collect()
    }
}

/// Describes every object of `scene` with `method` (refused beyond [`MAX_PAIRS`]).
pub fn describe_all(
    model: &Model,
    scene: &Scene,
    method: Method,
    opts: &Options,
) -> Result<Vec<Expression>> {
    check_budget(scene, None)?;
    let all = match method {
        Method::Learned => select::learned::describe_all(model, scene, opts),
        Method::Checked => select::checked::describe_all(model, scene, opts),
        Method::Krreg => (0..scene.len())
            .map(|t| {
                select::krreg::describe(model, scene, t, opts)
                    .unwrap_or_else(|_| Expression::none(t, Method::Krreg))
            })
            .collect(),
    };
    Ok(all
        .into_iter()
        .map(|e| e.seen_from(scene, opts.view))
        .collect())
}
