//! Any bytes as a scene file (one line of a scene set): a scene or an error, never a panic;
//! a scene that parses is annotated by every method with the bundled model.

use refexp::annotate::{annotate_line, Targets};
use refexp::{Method, Model, Options};

static WEIGHTS: &[u8] = include_bytes!("../../../../python/refexp/weights/default.safetensors");

fn main() {
    let model = Model::from_bytes(WEIGHTS).expect("the bundled model");
    afl::fuzz!(|data: &[u8]| {
        let Ok(text) = std::str::from_utf8(data) else {
            return;
        };
        if refexp::io::scene_file::parse(text).is_err() {
            return;
        }
        for method in [Method::Learned, Method::Krreg, Method::Checked] {
            let opts = Options {
                method,
                ..Options::default()
            };
            if let Ok(a) = annotate_line(&model, text, &opts, Targets::All) {
                assert_eq!(a.expressions.len(), a.scene.len());
            }
        }
    });
}
