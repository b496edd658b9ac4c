//! Boxes: the networks' encoding, the input formats, the checks every box passes, IoU.
//! The vocabulary at the bottom: used by everything, using nothing but the error type.
//!
//! Encoding (the paper's, see `docs/notes.md` of the data share): each box is `(x, y, w, h)`
//! with `(x, y)` the top-left corner, everything divided by the image width (x, w) or height
//! (y, h).

use std::str::FromStr;

use crate::error::{input_err, Error, Result};

/// A box in the networks' encoding: normalised top-left `(x, y)`, width, height.
pub type BoxXywh = [f32; 4];

/// How far (in normalised units) a box may reach outside `[0, 1]`: detectors often return
/// corners a few pixels outside the image.
pub const COORD_TOLERANCE: f32 = 0.02;

/// How the four numbers of an input box are laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoxFormat {
    /// `(x1, y1, x2, y2)`: torchvision detection output.
    Xyxy,
    /// `(x, y, w, h)` with `(x, y)` the top-left corner: COCO and the paper.
    Xywh,
    /// `(cx, cy, w, h)`: ROS `vision_msgs` centre + size.
    Cxcywh,
}

impl FromStr for BoxFormat {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "xyxy" => Ok(BoxFormat::Xyxy),
            "xywh" => Ok(BoxFormat::Xywh),
            "cxcywh" => Ok(BoxFormat::Cxcywh),
            other => Err(input_err!(
                "box_format must be one of 'xyxy', 'xywh', 'cxcywh', got {other:?}"
            )),
        }
    }
}

impl BoxFormat {
    /// Converts one box to `(x, y, w, h)` in the input's units (pixels or normalised).
    pub fn to_xywh(self, b: [f32; 4]) -> [f32; 4] {
        match self {
            BoxFormat::Xyxy => [b[0], b[1], b[2] - b[0], b[3] - b[1]],
            BoxFormat::Xywh => b,
            BoxFormat::Cxcywh => [b[0] - 0.5 * b[2], b[1] - 0.5 * b[3], b[2], b[3]],
        }
    }

    /// The names of the four numbers, for error messages.
    pub fn fields(self) -> &'static str {
        match self {
            BoxFormat::Xyxy => "x1, y1, x2, y2",
            BoxFormat::Xywh => "x, y, w, h",
            BoxFormat::Cxcywh => "cx, cy, w, h",
        }
    }
}

/// Checks raw boxes (finite, non-negative size, inside the image up to [`COORD_TOLERANCE`]) and
/// encodes them as the networks expect. `what` names the boxes in error messages.
pub fn encode_boxes(
    raw: &[[f32; 4]],
    format: BoxFormat,
    image_size: Option<(f32, f32)>,
    what: &str,
) -> Result<Vec<BoxXywh>> {
    let (iw, ih) = match image_size {
        Some((w, h)) => {
            if !(w.is_finite() && h.is_finite() && w > 0.0 && h > 0.0) {
                return Err(input_err!(
                    "image_size must be (width, height) with positive finite numbers, got ({w}, {h})"
                ));
            }
            (w, h)
        }
        None => (1.0, 1.0),
    };
    let mut boxes = Vec::with_capacity(raw.len());
    for (i, b) in raw.iter().enumerate() {
        if b.iter().any(|v| !v.is_finite()) {
            return Err(input_err!(
                "{what} {i} ({}) = {b:?} contains NaN or infinity",
                format.fields()
            ));
        }
        let p = format.to_xywh(*b);
        if p[2] < 0.0 || p[3] < 0.0 {
            return Err(input_err!(
                "{what} {i} ({}) = {b:?} has a negative width or height ({} x {}); is box_format right?",
                format.fields(),
                p[2],
                p[3]
            ));
        }
        let q = [p[0] / iw, p[1] / ih, p[2] / iw, p[3] / ih];
        let lo = -COORD_TOLERANCE;
        let hi = 1.0 + COORD_TOLERANCE;
        if q[0] < lo || q[1] < lo || q[0] + q[2] > hi || q[1] + q[3] > hi {
            return Err(match image_size {
                None => input_err!(
                    "{what} {i} ({}) = {b:?} is outside [0, 1]: boxes must be normalised, \
                     or pass image_size=(width, height) for pixel boxes",
                    format.fields()
                ),
                Some((w, h)) => input_err!(
                    "{what} {i} ({}) = {b:?} lies outside the image of image_size=({w}, {h})",
                    format.fields()
                ),
            });
        }
        boxes.push(q);
    }
    Ok(boxes)
}

/// Intersection over union of two `(x, y, w, h)` boxes (0 when both are empty).
pub fn iou(a: &BoxXywh, b: &BoxXywh) -> f32 {
    let w = ((a[0] + a[2]).min(b[0] + b[2]) - a[0].max(b[0])).max(0.0);
    let h = ((a[1] + a[3]).min(b[1] + b[3]) - a[1].max(b[1])).max(0.0);
    let inter = w * h;
    let union = a[2] * a[3] + b[2] * b[3] - inter;
    if union > 0.0 {
        inter / union
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iou_of_boxes() {
        let a = [0.0, 0.0, 0.2, 0.2];
        assert!((iou(&a, &a) - 1.0).abs() < 1e-6);
        assert_eq!(iou(&a, &[0.5, 0.5, 0.1, 0.1]), 0.0);
        let half = iou(&a, &[0.1, 0.0, 0.2, 0.2]);
        assert!((half - 1.0 / 3.0).abs() < 1e-6, "{half}");
        assert_eq!(iou(&[0.1, 0.1, 0.0, 0.0], &[0.1, 0.1, 0.0, 0.0]), 0.0);
    }

    #[test]
    fn formats_convert_to_xywh() {
        assert_eq!(
            BoxFormat::Xyxy.to_xywh([1.0, 2.0, 4.0, 6.0]),
            [1.0, 2.0, 3.0, 4.0]
        );
        assert_eq!(
            BoxFormat::Cxcywh.to_xywh([2.0, 3.0, 2.0, 2.0]),
            [1.0, 2.0, 2.0, 2.0]
        );
        assert!("xxyy".parse::<BoxFormat>().is_err());
    }
}
