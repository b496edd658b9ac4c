//! Any bytes as what a person says (read as UTF-8, undecodable bytes replaced): the listener
//! answers, never panics, for both listeners, every frame, layout and voice; the phrase it
//! understood is said back; the utterance is cut at the stated length.

use refexp::grammar::lexicon::MAX_UTTERANCE_CHARS;
use refexp::grammar::parse::parse;
use refexp::grammar::spelling::closest_label;
use refexp::grammar::{render, Layout};
use refexp::listen::{Ear, Hearing, Voice};
use refexp::relation::Frame;
use refexp::{BoxFormat, Model, Scene};

static WEIGHTS: &[u8] = include_bytes!("../../../../python/refexp/weights/default.safetensors");

fn main() {
    let model = Model::from_bytes(WEIGHTS).expect("the bundled model");
    // The README's scene, with a class of two words.
    let boxes = [
        [437.0, 110.0, 527.0, 205.0],
        [9.0, 241.0, 123.0, 399.0],
        [500.0, 272.0, 592.0, 430.0],
        [142.0, 266.0, 218.0, 333.0],
        [75.0, 5.0, 183.0, 218.0],
        [261.0, 159.0, 422.0, 217.0],
        [300.0, 400.0, 360.0, 470.0],
    ];
    let labels = [
        "cup",
        "banana",
        "banana",
        "apple",
        "bottle",
        "scissors",
        "wine glass",
    ];
    let scene = Scene::new(&boxes, BoxFormat::Xyxy, Some((640.0, 576.0)), &labels)
        .expect("the example scene");
    let keys: Vec<&str> = (0..scene.names().len() as u32)
        .map(|c| scene.class_key(c))
        .collect();
    afl::fuzz!(|data: &[u8]| {
        let text = String::from_utf8_lossy(data);
        let parsed = parse(&text, &keys);
        assert_eq!(parsed.truncated, text.chars().count() > MAX_UTTERANCE_CHARS);
        for frame in [Frame::Camera, Frame::Facing] {
            for layout in [Layout::Image, Layout::Table] {
                for voice in [Voice::Person, Voice::Robot] {
                    let hearing = Hearing {
                        sigma: 0.3,
                        min_lead: 0.1,
                        frame,
                        layout,
                        voice,
                    };
                    let soft = Ear::new(Some(&model), &scene, hearing);
                    let a = soft.answer(&parsed, false);
                    assert_eq!(a.resolution.referent.is_none(), a.reason.is_some());
                    let strict = Ear::<Model>::new(None, &scene, hearing);
                    let b = strict.answer(&parsed, true);
                    assert_eq!(b.resolution.referent.is_none(), b.reason.is_some());
                }
            }
        }
        if let Some(m) = parsed.phrase.class.as_deref() {
            let _ = closest_label(m, &keys);
        }
        let said = render::phrase(
            &parsed.phrase,
            &|k| k.unwrap_or("one").to_string(),
            Layout::Image,
        );
        assert!(said.starts_with("the "));
    });
}
