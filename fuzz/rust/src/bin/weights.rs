//! Any bytes as a weights file: a model or a `ModelError`, never a panic. A model that
//! loads must describe a small scene with every method.

use refexp::{BoxFormat, Method, Model, Options, Scene};

fn main() {
    let scene = Scene::new(
        &[
            [0.1, 0.1, 0.2, 0.2],
            [0.5, 0.1, 0.2, 0.2],
            [0.3, 0.5, 0.3, 0.3],
        ],
        BoxFormat::Xywh,
        None,
        &["cup", "cup", "book"],
    )
    .expect("a valid scene");
    afl::fuzz!(|data: &[u8]| {
        if let Ok(model) = Model::from_bytes(data) {
            for method in [Method::Learned, Method::Krreg, Method::Checked] {
                let opts = Options {
                    method,
                    ..Options::default()
                };
                let e = refexp::describe(&model, &scene, 0, &opts).expect("a valid target");
                assert!(e.text.is_empty() || e.text.starts_with("the "));
            }
        }
    });
}
