//! The stateful speaker for a stream of frames: words that stay put while they still work.
//!
//! A detector's boxes jitter and objects drop out for a frame, so describing every frame from
//! scratch makes the words for one cup flip between "left of the laptop" and "in front of the
//! plate" several times a second. [`Speaker`] keeps, per tracked object, the words it said
//! last and says them again while they still pass the listener check: the soft listener picks
//! the target with a lead of at least [`StreamOptions::hold_lead`] (a lower threshold than
//! the speaking margin: hysteresis) and the strict listener picks it alone. It changes the
//! words when:
//! * the old words fail that check (wrong or too unclear): [`Continuity::Replaced`];
//! * a much better expression (a more natural form, or a soft lead wider by
//!   [`StreamOptions::better_by`]) has been the fresh choice for
//!   [`StreamOptions::switch_after`] frames in a row: [`Continuity::Improved`].
//!
//! **Tracks.** With track ids from the caller's tracker, objects are matched by id. Without,
//! each object is matched to the previous frame's object of the same label with the highest
//! IoU, at least [`StreamOptions::min_iou`], greedily from the highest IoU down (one-to-one);
//! an unmatched object starts a new track. Use track ids on every frame or on none.
//!
//! **Memory.** An object missed by the detector is remembered at its last box for
//! [`StreamOptions::memory`] frames: people still see it, so it stays a possible reference
//! and a distractor. Remembered objects follow the frame's own objects in the scene the
//! speaker works on, so an index `>= N` in an expression names one of them (see
//! [`Speaker::track_ids`]).
//!
//! **Frames.** Every call is a new frame, so tracks age and a still scene forgets what left it.
//! A caller that describes several objects of one frame passes the same `frame_id` (a
//! sequence number or a time stamp) with each: a call whose `frame_id` equals the previous
//! call's is the same frame, does not advance the tracks, and must have the same input.
//!
//! **Targets.** By index into the frame, or by track id ([`Target::Track`]): a target the
//! detector missed in this frame but the speaker remembers can still be described (its index
//! in the expression is then `>= N`).
//!
//! **The check on held words** is the one every fresh expression passes: the soft listener's
//! lead at least `hold_lead`, the strict listener picks the target alone, on every frame.

use std::collections::HashMap;

use crate::error::{input_err, Result};
use crate::expression::{Continuity, Expression};
use crate::geom::{BoxFormat, BoxXywh};
use crate::nets::model::Model;
use crate::options::Options;
use crate::scene::{Scene, MAX_OBJECTS};
use crate::speak::held::{check, Words};

/// The stateful speaker's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StreamOptions {
    /// The soft lead old words must keep to be said again (the speaking margin is higher).
    pub hold_lead: f32,
    /// Frames a much better expression must be the fresh choice before the words change.
    pub switch_after: u32,
    /// How much wider a fresh expression's soft lead must be to count as much better.
    pub better_by: f32,
    /// Smallest IoU that matches an object to the previous frame's (without track ids).
    pub min_iou: f32,
    /// Frames an object missed by the detector is remembered.
    pub memory: u32,
}

impl Default for StreamOptions {
    fn default() -> Self {
        StreamOptions {
            hold_lead: 0.1,
            switch_after: 10,
            better_by: 0.3,
            min_iou: 0.3,
            memory: 5,
        }
    }
}

impl StreamOptions {
    /// Checks the ranges.
    pub fn checked(self) -> Result<StreamOptions> {
        let unit = |v: f32| v.is_finite() && (0.0..=1.0).contains(&v);
        if !(unit(self.hold_lead) && self.hold_lead < 1.0) {
            return Err(input_err!(
                "hold_lead must be in [0, 1), got {}",
                self.hold_lead
            ));
        }
        if !unit(self.better_by) {
            return Err(input_err!(
                "better_by must be in [0, 1], got {}",
                self.better_by
            ));
        }
        if !(unit(self.min_iou) && self.min_iou > 0.0) {
            return Err(input_err!(
                "min_iou must be in (0, 1], got {}",
                self.min_iou
            ));
        }
        if self.switch_after == 0 {
            return Err(input_err!("switch_after must be at least 1 frame"));
        }
        Ok(self)
    }
}

/// Which object to describe.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// Index into the frame's objects.
    Index(usize),
    /// A track id: an object of the frame, or one the speaker remembers.
    Track(i64),
}

/// One tracked object.
#[derive(Clone, Debug)]
struct Track {
    id: i64,
    /// The spelling last seen, and the class key that matches objects to the track.
    label: String,
    key: String,
    bx: BoxXywh,
    depth: Option<f32>,
    missed: u32,
}

/// The words held for one track.
#[derive(Clone, Debug)]
struct Held {
    /// The class key of the object the words were said of.
    key: String,
    words: Words,
    /// A different fresh choice that is much better, and for how many frames in a row.
    challenger: Option<(Words, u32)>,
}

/// One frame's input, to recognise a repeated call on it.
#[derive(Clone, Debug, PartialEq)]
struct Seen {
    boxes: Vec<BoxXywh>,
    labels: Vec<String>,
    depth: Option<Vec<f32>>,
    ids: Option<Vec<i64>>,
}

/// The stateful speaker (see the module docs). Not shared between threads by itself: the
/// Python class wraps it in a lock.
#[derive(Clone, Debug, Default)]
pub struct Speaker {
    opts: StreamOptions,
    tracks: Vec<Track>,
    next_id: i64,
    held: HashMap<i64, Held>,
    seen: Option<Seen>,
    /// The `frame_id` of the last call, when it gave one.
    frame_id: Option<String>,
    /// The scene of the last frame (its objects, then the remembered ones) and their ids.
    work: Option<(Scene, Vec<i64>)>,
}

impl Speaker {
    /// A speaker with no history.
    pub fn new(opts: StreamOptions) -> Result<Speaker> {
        Ok(Speaker {
            opts: opts.checked()?,
            ..Speaker::default()
        })
    }

    /// The settings.
    pub fn options(&self) -> StreamOptions {
        self.opts
    }

    /// Forgets every track and every word said.
    pub fn reset(&mut self) {
        *self = Speaker {
            opts: self.opts,
            ..Speaker::default()
        };
    }

    /// Track ids of the last frame's objects, then of the objects it remembers (the indices
    /// `>= N` an expression may name).
    pub fn track_ids(&self) -> &[i64] {
        self.work.as_ref().map_or(&[], |w| &w.1)
    }

    /// The scene of the last frame as the speaker sees it: its objects, then the remembered
    /// ones.
    pub fn work_scene(&self) -> Option<&Scene> {
        self.work.as_ref().map(|w| &w.0)
    }

    /// Describes `target` of `scene` (one frame), keeping the words of earlier frames while
    /// they still work. `track_ids`, when given, has one id per object; `frame_id` marks a
    /// repeated frame (see the module docs).
    #[allow(clippy::too_many_arguments)]
    pub fn describe(
        &mut self,
        model: &Model,
        scene: &Scene,
        track_ids: Option<&[i64]>,
        frame_id: Option<&str>,
        target: Target,
        opts: &Options,
    ) -> Result<Expression> {
        if let Target::Index(t) = target {
            scene.check_target(t)?;
        }
        self.observe(scene, track_ids, frame_id)?;
        let Some((work, ids)) = self.work.as_ref() else {
            return Err(input_err!("the stream has no frame"));
        };
        let t = match target {
            Target::Index(t) => t,
            Target::Track(id) => ids.iter().position(|&i| i == id).ok_or_else(|| {
                input_err!(
                    "target_track {id} is neither in this frame nor remembered (tracks: {ids:?})"
                )
            })?,
        };
        let id = ids[t];
        let key = work.class_key(work.class(t)).to_string();
        let fresh = crate::describe_in_camera_frame(model, work, t, opts)?;
        let fresh_words = Words::of(&fresh, work);
        let held = self.held.get(&id).filter(|h| h.key == key);
        let hold = Options {
            min_lead: self.opts.hold_lead,
            ..*opts
        };
        let mut challenger = None;
        let (mut e, continuity) = match held {
            None => (fresh, Continuity::New),
            // The same words as before are kept words, whatever the method's check says.
            Some(h) if fresh_words.as_ref().is_some_and(|w| w.same(&h.words)) => {
                (fresh, Continuity::Kept)
            }
            Some(h) => match check(model, work, t, &h.words, &hold) {
                // The old words fail: new ones, unless the fresh ones fail as well (nothing
                // is unambiguous now; changing words would not help the listener). Then the
                // old words are said again, marked not unique.
                Some((kept, false)) if !fresh.unique => (kept, Continuity::Kept),
                None | Some((_, false)) => (fresh, Continuity::Replaced),
                Some((kept, true)) => {
                    let better = fresh_words.as_ref().filter(|_| fresh.unique).and_then(|w| {
                        let (f, passes) = check(model, work, t, w, opts)?;
                        let (lf, lk) = (f.lead.unwrap_or(0.0), kept.lead.unwrap_or(0.0));
                        // Much better: fewer words, or a much wider lead.
                        let much = w.len() < h.words.len() || lf - lk >= self.opts.better_by;
                        (passes && much).then_some(w)
                    });
                    match better {
                        Some(w) => {
                            let frames = match &h.challenger {
                                Some((c, k)) if c.same(w) => k + 1,
                                _ => 1,
                            };
                            if frames >= self.opts.switch_after {
                                (fresh, Continuity::Improved)
                            } else {
                                challenger = Some((w.clone(), frames));
                                (kept, Continuity::Kept)
                            }
                        }
                        None => (kept, Continuity::Kept),
                    }
                }
            },
        };
        match Words::of(&e, work) {
            Some(words) => {
                self.held.insert(
                    id,
                    Held {
                        key,
                        words,
                        challenger,
                    },
                );
            }
            None => {
                self.held.remove(&id);
            }
        }
        e.continuity = Some(continuity);
        Ok(e.seen_from(work, opts.view))
    }

    /// Takes in a frame: matches its objects to the tracks, ages the missed ones, and builds
    /// the scene to speak about. A repeated frame (the previous call's `frame_id`) changes
    /// nothing.
    fn observe(
        &mut self,
        scene: &Scene,
        track_ids: Option<&[i64]>,
        frame_id: Option<&str>,
    ) -> Result<()> {
        let n = scene.len();
        if let Some(ids) = track_ids {
            if ids.len() != n {
                return Err(input_err!(
                    "got {n} boxes but {} track ids: track_ids must have one id per object",
                    ids.len()
                ));
            }
            let mut sorted = ids.to_vec();
            sorted.sort_unstable();
            if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
                return Err(input_err!(
                    "track id {} appears twice in one frame: ids must be unique",
                    w[0]
                ));
            }
        }
        let seen = Seen {
            boxes: scene.boxes().to_vec(),
            labels: (0..n).map(|i| scene.label(i).to_string()).collect(),
            depth: scene.depth().map(<[f32]>::to_vec),
            ids: track_ids.map(<[i64]>::to_vec),
        };
        if let (Some(f), Some(last)) = (frame_id, self.frame_id.as_deref()) {
            if f == last && self.work.is_some() {
                if self.seen.as_ref() != Some(&seen) {
                    return Err(input_err!(
                        "frame_id {f:?} repeats the previous call's, but the boxes, labels, \
                         depths or track ids differ: a repeated frame must be the same frame"
                    ));
                }
                return Ok(());
            }
        }
        let ids = match track_ids {
            Some(ids) => ids.to_vec(),
            None => self.associate(scene),
        };
        for t in &mut self.tracks {
            t.missed += 1;
        }
        for (k, &id) in ids.iter().enumerate() {
            let now = Track {
                id,
                label: seen.labels[k].clone(),
                key: scene.class_key(scene.class(k)).to_string(),
                bx: seen.boxes[k],
                depth: scene.depth().map(|d| d[k]),
                missed: 0,
            };
            match self.tracks.iter_mut().find(|t| t.id == id) {
                Some(t) => *t = now,
                None => self.tracks.push(now),
            }
            self.next_id = self.next_id.max(id.saturating_add(1));
        }
        let memory = self.opts.memory;
        self.tracks.retain(|t| t.missed <= memory);
        let live: std::collections::HashSet<i64> = self.tracks.iter().map(|t| t.id).collect();
        self.held.retain(|id, _| live.contains(id));
        // The frame's objects, then the remembered ones (consistent in having depth or not).
        let with_depth = scene.depth().is_some();
        let remembered: Vec<&Track> = self
            .tracks
            .iter()
            .filter(|t| t.missed > 0 && t.depth.is_some() == with_depth)
            .take(MAX_OBJECTS.saturating_sub(n))
            .collect();
        let work = if remembered.is_empty() {
            scene.clone()
        } else {
            let mut boxes = seen.boxes.clone();
            let mut labels = seen.labels.clone();
            boxes.extend(remembered.iter().map(|t| t.bx));
            labels.extend(remembered.iter().map(|t| t.label.clone()));
            let s = Scene::new(&boxes, BoxFormat::Xywh, None, &labels)?;
            match scene.depth() {
                Some(d) => {
                    let mut all = d.to_vec();
                    all.extend(remembered.iter().filter_map(|t| t.depth));
                    s.with_depth(&all)?
                }
                None => s,
            }
        };
        let mut all_ids = ids;
        all_ids.extend(remembered.iter().map(|t| t.id));
        self.work = Some((work, all_ids));
        self.seen = Some(seen);
        self.frame_id = frame_id.map(str::to_owned);
        Ok(())
    }

    /// Track ids for the objects of `scene` by IoU with the tracks of the same label (see
    /// the module docs).
    fn associate(&mut self, scene: &Scene) -> Vec<i64> {
        let n = scene.len();
        let mut pairs: Vec<(f32, usize, usize)> = Vec::new();
        for k in 0..n {
            for (j, t) in self.tracks.iter().enumerate() {
                if t.key == scene.class_key(scene.class(k)) {
                    let v = crate::geom::iou(&scene.boxes()[k], &t.bx);
                    if v >= self.opts.min_iou {
                        pairs.push((v, k, j));
                    }
                }
            }
        }
        pairs.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let mut ids: Vec<Option<i64>> = vec![None; n];
        let mut taken = vec![false; self.tracks.len()];
        for (_, k, j) in pairs {
            if ids[k].is_none() && !taken[j] {
                ids[k] = Some(self.tracks[j].id);
                taken[j] = true;
            }
        }
        ids.into_iter()
            .map(|id| {
                id.unwrap_or_else(|| {
                    let new = self.next_id;
                    self.next_id = self.next_id.saturating_add(1);
                    new
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_are_checked() {
        assert!(StreamOptions::default().checked().is_ok());
        for bad in [
            StreamOptions {
                hold_lead: 1.0,
                ..Default::default()
            },
            StreamOptions {
                min_iou: 0.0,
                ..Default::default()
            },
            StreamOptions {
                switch_after: 0,
                ..Default::default()
            },
            StreamOptions {
                better_by: f32::NAN,
                ..Default::default()
            },
        ] {
            assert!(bad.checked().is_err(), "{bad:?}");
        }
    }
}
