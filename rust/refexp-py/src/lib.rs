//! The Python bindings of refexp (`refexp._refexp`): the only crate that knows Python. It
//! extracts inputs (once, with errors that name the argument), releases the GIL for the
//! core's work, wraps the core's results and maps its errors onto the hierarchy defined in
//! `refexp/errors.py`. One file per exposed type.

mod alloc;
mod convert;
mod data;
mod errors;
mod expression;
mod labels;
mod model;
mod options;
mod pairs;
mod plain;
mod scene;
mod speaker;

use pyo3::prelude::*;
use pyo3::types::PyTuple;
use refexp::relation::Relation;

use crate::convert::decimal;

/// The allocator of the engine's memory ([`alloc`]).
#[global_allocator]
static GLOBAL: alloc::Mimalloc = alloc::Mimalloc;

/// The instruction-set path the kernels use on this CPU: "avx512", "avx2" or "portable".
#[pyfunction]
fn simd_path() -> &'static str {
    refexp::nets::kernel::Isa::current().name()
}

/// Threads of refexp's pool (`REFEXP_NUM_THREADS`, else one per core).
#[pyfunction]
fn num_threads() -> usize {
    refexp::parallel::threads()
}

/// Turns rayon parallelism on or off for this process (also: environment `REFEXP_PARALLEL=0`).
#[pyfunction]
fn set_parallel(enabled: bool) {
    refexp::parallel::set_enabled(enabled);
}

/// Whether rayon parallelism is on.
#[pyfunction]
fn parallel_enabled() -> bool {
    refexp::parallel::enabled()
}

#[pymodule]
#[pyo3(name = "_refexp")]
fn refexp_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    use refexp::options as o;
    let py = m.py();
    m.add_class::<model::PyModel>()?;
    m.add_class::<expression::PyExpression>()?;
    m.add_class::<options::PyOptions>()?;
    m.add_class::<speaker::PySpeaker>()?;
    m.add_class::<data::PyCoco>()?;
    m.add_class::<scene::PyScene>()?;
    m.add_class::<pairs::PyPairs>()?;
    m.add_function(wrap_pyfunction!(scene::describe, m)?)?;
    m.add_function(wrap_pyfunction!(scene::describe_plain, m)?)?;
    m.add_function(wrap_pyfunction!(scene::describe_batch, m)?)?;
    m.add_function(wrap_pyfunction!(plain::learned_warned, m)?)?;
    m.add_function(wrap_pyfunction!(plain::set_learned_warned, m)?)?;
    m.add_function(wrap_pyfunction!(scene::decide, m)?)?;
    m.add_function(wrap_pyfunction!(scene::label_key, m)?)?;
    m.add_function(wrap_pyfunction!(scene::normalise_text, m)?)?;
    m.add_function(wrap_pyfunction!(scene::parse_words, m)?)?;
    m.add_function(wrap_pyfunction!(scene::lexicon, m)?)?;
    m.add_function(wrap_pyfunction!(expression::_expression, m)?)?;
    m.add_function(wrap_pyfunction!(options::_options, m)?)?;
    m.add_function(wrap_pyfunction!(data::parse_scene, m)?)?;
    m.add_function(wrap_pyfunction!(data::read_scene, m)?)?;
    m.add_function(wrap_pyfunction!(data::annotate_lines, m)?)?;
    m.add_function(wrap_pyfunction!(simd_path, m)?)?;
    m.add_function(wrap_pyfunction!(num_threads, m)?)?;
    m.add_function(wrap_pyfunction!(set_parallel, m)?)?;
    m.add_function(wrap_pyfunction!(parallel_enabled, m)?)?;
    m.add(
        "RELATIONS",
        PyTuple::new(py, Relation::ALL.map(Relation::key))?,
    )?;
    m.add(
        "MIRRORED",
        PyTuple::new(py, Relation::ALL.map(|r| r.mirrored().key()))?,
    )?;
    m.add(
        "PHRASES",
        PyTuple::new(py, Relation::ALL.map(Relation::phrase))?,
    )?;
    m.add("OPTION_NAMES", PyTuple::new(py, options::NAMES)?)?;
    m.add("FORMAT_VERSION", refexp::nets::weights::FORMAT_VERSION)?;
    m.add("MAX_OBJECTS", refexp::scene::MAX_OBJECTS)?;
    m.add("MAX_PAIRS", refexp::MAX_PAIRS)?;
    m.add("MAX_SCENE_BYTES", refexp::io::MAX_SCENE_BYTES)?;
    m.add("COORD_TOLERANCE", decimal(refexp::geom::COORD_TOLERANCE))?;
    m.add("DEFAULT_THRESHOLD", decimal(o::DEFAULT_THRESHOLD))?;
    m.add("DEFAULT_SIGMA", decimal(o::DEFAULT_SIGMA))?;
    m.add("DEFAULT_MIN_LEAD", decimal(o::DEFAULT_MIN_LEAD))?;
    m.add("DEFAULT_LISTEN_LEAD", decimal(o::DEFAULT_LISTEN_LEAD))?;
    m.add("POSITION_GAP", decimal(refexp::listen::POSITION_GAP))?;
    m.add("MIN_FIT", decimal(refexp::listen::MIN_FIT))?;
    m.add("DEPTH_GAP", decimal(refexp::relation::DEPTH_GAP))?;
    m.add(
        "MAX_UTTERANCE_CHARS",
        refexp::grammar::lexicon::MAX_UTTERANCE_CHARS,
    )?;
    Ok(())
}
