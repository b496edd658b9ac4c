//! Hearing a phrase in a scene: both listeners' scores of every candidate ([`Ear::hear`]),
//! and the answer to an utterance ([`Ear::answer`]): a referent, or why there is none.

use std::cell::{OnceCell, RefCell};
use std::rc::Rc;

use super::position::{along_shared, middle_in, position_in, Entry};
use super::proximity::{between, distance, to_objects, to_person};
use super::{decide, fitted, heard_presence, heard_rule, referent, Resolution, Scores};
use crate::grammar::parse::Parsed;
use crate::grammar::{Axis, Landmark, Layout, Person, Phrase, Qualifier};
use crate::nets::Networks;
use crate::relation::{Frame, Relation, COUNT};
use crate::scene::Scene;

/// Where the soft listener's presences come from: the networks (any [`Networks`]), or a
/// speaker's table of the presences it has already computed.
pub trait Presences {
    /// p(r) for every relation, for each pair `(a, b)` of `scene`, appended to `out`.
    fn presences(&self, scene: &Scene, pairs: &[(usize, usize)], out: &mut Vec<[f32; COUNT]>);
}

impl<N: Networks> Presences for N {
    fn presences(&self, scene: &Scene, pairs: &[(usize, usize)], out: &mut Vec<[f32; COUNT]>) {
        self.with_work(scene, |w| self.presence(w, scene, pairs, out));
    }
}

/// Who said the words: "you" and "me" point at different people for each.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Voice {
    /// A person said them to the robot: "me" is the person, "you" the robot (the camera).
    #[default]
    Person,
    /// The robot said them to a person (its own words, heard to check them).
    Robot,
}

/// How a listener hears: the soft listener's distance scale and the lead it needs, where
/// the person is (`frame`), what the image's vertical axis means, and who spoke.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hearing {
    pub sigma: f32,
    pub min_lead: f32,
    pub frame: Frame,
    pub layout: Layout,
    pub voice: Voice,
}

impl Hearing {
    /// How the robot hears its own words while choosing them: in the camera's frame (the
    /// words are turned for the listener afterwards), with the speaking settings.
    pub fn robot(opts: &crate::options::Options) -> Hearing {
        Hearing {
            sigma: opts.sigma,
            min_lead: opts.min_lead,
            frame: Frame::Camera,
            layout: opts.view.layout,
            voice: Voice::Robot,
        }
    }
}

/// Why an answer names no object.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Reason {
    /// Several objects fit about equally (or a plural was said).
    Ambiguous,
    /// No object fits the words.
    NothingFits,
    /// The words name a class the scene does not have.
    NotSeen,
    /// No word for an object was heard at all.
    NoObject,
}

impl Reason {
    /// The name used in the API.
    pub fn name(self) -> &'static str {
        match self {
            Reason::Ambiguous => "ambiguous",
            Reason::NothingFits => "nothing fits",
            Reason::NotSeen => "not seen",
            Reason::NoObject => "no object",
        }
    }
}

/// The answer to an utterance.
#[derive(Clone, Debug, PartialEq)]
pub struct Answer {
    /// The listener's verdict over the candidates.
    pub resolution: Resolution,
    /// Why there is no referent (None when there is one).
    pub reason: Option<Reason>,
    /// A class the words name that the scene does not have (the object's or a reference's).
    pub missing: Option<String>,
}

/// A listener of one scene: soft (with the networks' RPN) and strict at once.
pub struct Ear<'a, N: Presences> {
    /// The networks of the soft listener; None for the strict listener alone.
    pub nets: Option<&'a N>,
    pub scene: &'a Scene,
    pub hearing: Hearing,
    memo: Memo,
}

/// The candidates of a phrase: every object (None: "the one ...") or those of a class.
type Class = Option<u32>;

/// What an ear works out once and then reuses, as often as its phrases ask: each class's
/// objects, their order along each axis, and the objects each reference phrase means. These
/// depend on nothing but the scene and the hearing, both fixed for an ear, so reusing them
/// gives what working them out again would (a checked speaker hears tens of phrases that
/// share them).
#[derive(Default)]
struct Memo {
    /// Every object ("the one ...").
    all: OnceCell<Vec<usize>>,
    /// By class and axis ([`Ear::order`]).
    orders: RefCell<Vec<Option<Order>>>,
    references: RefCell<Vec<(Phrase, Rc<Meant>)>>,
}

type Pair = (Vec<f32>, Vec<f32>);

/// The scores of `candidates` for a phrase whose qualifiers gave `pairs` (each qualifier's
/// soft and strict scores by candidate), in the order said: their products, the soft ones
/// all 0 unless `soft_too`.
fn combined(candidates: &[usize], soft_too: bool, pairs: impl Iterator<Item = Pair>) -> Scores {
    let start = f32::from(u8::from(soft_too));
    let mut soft: Vec<(usize, f32)> = candidates.iter().map(|&o| (o, start)).collect();
    let mut strict: Vec<(usize, f32)> = candidates.iter().map(|&o| (o, 1.0)).collect();
    for (s, t) in pairs {
        for (e, b) in strict.iter_mut().zip(&t) {
            e.1 *= b;
        }
        for (e, a) in soft.iter_mut().zip(&s) {
            e.1 *= a;
        }
    }
    Scores { soft, strict }
}

/// How many axes there are ([`Axis`]).
const AXES: usize = 4;
const _: () = assert!(Axis::Size as usize + 1 == AXES);

/// Objects along an axis ([`super::position::along`]).
type Order = Rc<[Entry]>;

/// The objects a reference phrase means for the soft and the strict listener.
pub type Meant = (Vec<usize>, Vec<usize>);

impl<'a, N: Presences> Ear<'a, N> {
    /// A listener of `scene` hearing as `hearing`, its soft side with `nets` (None: the
    /// strict listener alone).
    pub fn new(nets: Option<&'a N>, scene: &'a Scene, hearing: Hearing) -> Self {
        Ear {
            nets,
            scene,
            hearing,
            memo: Memo::default(),
        }
    }
}

impl<N: Presences> Ear<'_, N> {
    /// The candidates of a phrase naming class `key`: Some(None) for every object (no key:
    /// "the one ..."), Some(Some(c)) for the objects of class c, None for a class the scene
    /// does not have (no candidates).
    fn class(&self, key: Option<&str>) -> Option<Class> {
        match key {
            None => Some(None),
            Some(k) => self.scene.class_of_key(k).map(Some),
        }
    }

    /// The objects of class `key`; every object for None ("the one ..."); none for a class
    /// the scene does not have.
    pub fn members(&self, key: Option<&str>) -> &[usize] {
        match self.class(key) {
            Some(c) => self.members_of(c),
            None => &[],
        }
    }

    /// The objects of class `c` (by id).
    pub fn class_members(&self, c: u32) -> &[usize] {
        self.members_of(Some(c))
    }

    fn members_of(&self, class: Class) -> &[usize] {
        match class {
            None => self
                .memo
                .all
                .get_or_init(|| (0..self.scene.len()).collect()),
            Some(c) => self.scene.members(c),
        }
    }

    /// The objects of `class` along `axis` ([`super::position::along`]).
    pub fn order(&self, class: Class, axis: Axis) -> Rc<[Entry]> {
        // By class (every object first, then by class id), then axis.
        let at = class.map_or(0, |c| c as usize + 1) * AXES + axis as usize;
        if let Some(Some(o)) = self.memo.orders.borrow().get(at) {
            return o.clone();
        }
        let o = along_shared(self.scene, self.members_of(class), axis);
        let mut orders = self.memo.orders.borrow_mut();
        if orders.len() <= at {
            orders.resize((self.scene.names().len() + 1) * AXES, None);
        }
        if let Some(slot) = orders.get_mut(at) {
            *slot = Some(o.clone());
        }
        o
    }

    /// Both listeners' scores of every candidate of `phrase` (the objects of its class).
    pub fn hear(&self, phrase: &Phrase) -> Scores {
        self.scores(phrase, true)
    }

    /// The strict listener's scores alone (`hear(phrase).strict`), without the soft
    /// listener's work (its presences, above all).
    pub fn hear_strict(&self, phrase: &Phrase) -> Vec<(usize, f32)> {
        self.scores(phrase, false).strict
    }

    /// Both listeners' scores; the soft ones all 0 unless `soft`.
    fn scores(&self, phrase: &Phrase, soft_too: bool) -> Scores {
        match self.class(phrase.class.as_deref()) {
            Some(class) => self.scores_in(class, &phrase.qualifiers, soft_too),
            None => combined(&[], soft_too, std::iter::empty()),
        }
    }

    /// What [`Ear::hear`] (`soft_too`; else [`Ear::hear_strict`], the soft scores all 0)
    /// gives for a phrase of class `class` (by id) with `qualifiers`, the class not looked
    /// up by its key.
    pub fn hear_in(&self, class: u32, qualifiers: &[Qualifier], soft_too: bool) -> Scores {
        self.scores_in(Some(class), qualifiers, soft_too)
    }

    fn scores_in(&self, class: Class, qualifiers: &[Qualifier], soft_too: bool) -> Scores {
        let candidates = self.members_of(class);
        let pairs = qualifiers
            .iter()
            .map(|q| self.qualifier(q, Some(class), candidates, soft_too));
        combined(candidates, soft_too, pairs)
    }

    /// What [`Ear::hear`] (`soft_too`; else [`Ear::hear_strict`], the soft scores all 0)
    /// gives for "the <class of `candidates`> r.. the \<v\> (and r.. the \<w\>)": each of `said`
    /// the relations (as said, in the hearing's frame) to one object, the reference phrase
    /// being one both listeners take to mean that object alone (a class of one, or words
    /// that single it out). Nothing is parsed or looked up: a speaker hearing its own words.
    pub fn hear_relations(
        &self,
        candidates: &[usize],
        said: &[(&[Relation], usize)],
        soft_too: bool,
    ) -> Scores {
        let pairs = said.iter().map(|&(relations, v)| {
            self.relation_scores(candidates, relations, &[v], &[v], soft_too)
        });
        combined(candidates, soft_too, pairs)
    }

    /// The objects a reference phrase means, for the soft and the strict listener: the one
    /// it singles out when it does, else every candidate that fits it at all.
    pub fn references(&self, phrase: &Phrase) -> Rc<Meant> {
        let found = self
            .memo
            .references
            .borrow()
            .iter()
            .find_map(|e| (&e.0 == phrase).then(|| e.1.clone()));
        let meant = match found {
            Some(m) => m,
            None => {
                let m = Rc::new(self.find_references(phrase));
                let mut memo = self.memo.references.borrow_mut();
                memo.push((phrase.clone(), m.clone()));
                m
            }
        };
        meant
    }

    fn find_references(&self, phrase: &Phrase) -> Meant {
        let s = self.hear(phrase);
        if phrase.qualifiers.is_empty() {
            let all: Vec<usize> = s.soft.iter().map(|e| e.0).collect();
            return (all.clone(), all);
        }
        let pick = |scores: &[(usize, f32)], lead: f32| match referent(scores, lead) {
            Some(r) => vec![r],
            None => scores.iter().filter(|e| e.1 > 0.0).map(|e| e.0).collect(),
        };
        (pick(&s.soft, self.hearing.min_lead), pick(&s.strict, 0.0))
    }

    /// The frame a side is in: the person's when it is theirs (or nobody's), the camera's
    /// when it is the robot's.
    fn side_frame(&self, who: Option<Person>) -> Frame {
        if self.is_robot(who) {
            Frame::Camera
        } else {
            self.hearing.frame
        }
    }

    /// Whether `who` (a person word, as said) is the robot.
    fn is_robot(&self, who: Option<Person>) -> bool {
        matches!(
            (who, self.hearing.voice),
            (Some(Person::Addressee), Voice::Person) | (Some(Person::Speaker), Voice::Robot)
        )
    }

    /// The scores of `candidates` (the objects of `class`: None for a class the scene does
    /// not have, when there are none) for qualifier `q`; the soft ones may be left out
    /// (empty) unless `soft`.
    fn qualifier(
        &self,
        q: &Qualifier,
        class: Option<Class>,
        candidates: &[usize],
        soft: bool,
    ) -> Pair {
        let (scene, layout) = (self.scene, self.hearing.layout);
        let order = |axis| match class {
            Some(c) => self.order(c, axis),
            None => Rc::from(Vec::new()),
        };
        match q {
            Qualifier::Position(p, who) => {
                let p = p.in_frame(self.side_frame(*who), layout);
                position_in(candidates, &order(p.axis), p)
            }
            Qualifier::Middle(axis) => middle_in(candidates, &order(*axis)),
            Qualifier::Relations {
                relations,
                reference,
            } => {
                let meant = self.references(reference);
                self.relation_scores(candidates, relations, &meant.0, &meant.1, soft)
            }
            Qualifier::Nearest(l) | Qualifier::Farthest(l) => {
                let far = matches!(q, Qualifier::Farthest(_));
                match l {
                    Landmark::Object(ph) => {
                        let meant = self.references(ph);
                        (
                            to_objects(scene, candidates, &meant.0, far).0,
                            to_objects(scene, candidates, &meant.1, far).1,
                        )
                    }
                    Landmark::Person(p) => {
                        let facing =
                            !self.is_robot(Some(*p)) && self.hearing.frame == Frame::Facing;
                        to_person(scene, candidates, facing, far)
                    }
                }
            }
            Qualifier::Between(a, b) => {
                let (ma, mb) = (self.references(a), self.references(b));
                (
                    between(scene, candidates, &ma.0, &mb.0).0,
                    between(scene, candidates, &ma.1, &mb.1).1,
                )
            }
        }
    }

    /// The scores of `candidates` for `relations` (as said, in the hearing's frame) to one
    /// of the objects a reference phrase means: `soft_refs` to the soft listener (its
    /// scores left out, empty, unless `soft`), `strict_refs` to the strict one.
    fn relation_scores(
        &self,
        candidates: &[usize],
        relations: &[Relation],
        soft_refs: &[usize],
        strict_refs: &[usize],
        soft: bool,
    ) -> Pair {
        let soft = if soft {
            let camera: Vec<Relation> = relations
                .iter()
                .map(|r| r.in_frame(self.hearing.frame))
                .collect();
            self.soft_relations(candidates, &camera, soft_refs)
        } else {
            Vec::new()
        };
        (
            soft,
            self.strict_relations(candidates, relations, strict_refs),
        )
    }

    /// The soft listener's relation scores (0 without networks).
    fn soft_relations(&self, candidates: &[usize], rels: &[Relation], refs: &[usize]) -> Vec<f32> {
        let Some(nets) = self.nets else {
            return vec![0.0; candidates.len()];
        };
        let scene = self.scene;
        let pairs: Vec<(usize, usize)> = candidates
            .iter()
            .flat_map(|&o| refs.iter().filter(move |&&v| v != o).map(move |&v| (o, v)))
            .collect();
        let mut p: Vec<[f32; COUNT]> = Vec::with_capacity(pairs.len());
        if !pairs.is_empty() {
            nets.presences(scene, &pairs, &mut p);
        }
        let depth = scene.depth().is_some();
        let mut out = vec![0.0f32; candidates.len()];
        let mut k = 0;
        for (slot, &o) in out.iter_mut().zip(candidates) {
            for &v in refs.iter().filter(|&&v| v != o) {
                let heard = heard_presence(p[k], self.hearing.layout, depth);
                let fit: f32 = rels.iter().map(|r| fitted(heard[r.index()])).product();
                *slot = slot.max(fit * (-distance(scene, o, v) / self.hearing.sigma).exp());
                k += 1;
            }
        }
        out
    }

    /// The strict listener's scores of `candidates` for relations `rels` (as said, in the
    /// hearing's frame) to one of the objects `refs` (a candidate is never its own
    /// reference): 1 where every rule holds to one of them, else 0.
    pub fn strict_relations(
        &self,
        candidates: &[usize],
        rels: &[Relation],
        refs: &[usize],
    ) -> Vec<f32> {
        candidates
            .iter()
            .map(|&o| {
                let holds = refs.iter().any(|&v| self.rules_hold(o, rels, v));
                f32::from(u8::from(holds))
            })
            .collect()
    }

    /// Whether every rule of `rels` (as said, in the hearing's frame) holds for `o` to `v`,
    /// as the strict listener hears them (an object is never its own reference).
    pub fn rules_hold(&self, o: usize, rels: &[Relation], v: usize) -> bool {
        let (scene, layout, frame) = (self.scene, self.hearing.layout, self.hearing.frame);
        v != o
            && rels
                .iter()
                .all(|&r| heard_rule(scene, layout, r.in_frame(frame), o, v))
    }

    /// The answer to what a person said (`strict`: by the rules alone).
    pub fn answer(&self, parsed: &Parsed, strict: bool) -> Answer {
        let phrase = &parsed.phrase;
        let nothing = |reason, missing| Answer {
            resolution: decide(Vec::new(), 0.0),
            reason: Some(reason),
            missing,
        };
        if !parsed.heard_object {
            return nothing(Reason::NoObject, None);
        }
        if let Some(m) = missing_class(self.scene, phrase) {
            // No object of that class: every candidate (none, when it is the object's own
            // class) scores 0.
            let scores = self.hear(phrase);
            let scores = if strict { scores.strict } else { scores.soft };
            return Answer {
                resolution: Resolution {
                    referent: None,
                    score: 0.0,
                    lead: 0.0,
                    scores: scores.into_iter().map(|(o, _)| (o, 0.0)).collect(),
                    fits: false,
                },
                reason: Some(Reason::NotSeen),
                missing: Some(m),
            };
        }
        let scores = self.hear(phrase);
        let (scores, lead) = if strict {
            (scores.strict, 0.0)
        } else {
            (scores.soft, self.hearing.min_lead)
        };
        let several = phrase.plural && scores.iter().filter(|e| e.1 > 0.0).count() > 1;
        let mut resolution = decide(scores, lead);
        if several {
            resolution.referent = None;
        }
        let reason = match (resolution.referent, resolution.fits) {
            (Some(_), _) => None,
            (None, true) => Some(Reason::Ambiguous),
            (None, false) => Some(Reason::NothingFits),
        };
        Answer {
            resolution,
            reason,
            missing: None,
        }
    }
}

/// The first class `phrase` (or a reference in it) names that the scene does not have.
pub fn missing_class(scene: &Scene, phrase: &Phrase) -> Option<String> {
    if let Some(k) = &phrase.class {
        if scene.class_of_key(k).is_none() {
            return Some(k.clone());
        }
    }
    phrase.qualifiers.iter().find_map(|q| match q {
        Qualifier::Relations { reference, .. } => missing_class(scene, reference),
        Qualifier::Nearest(Landmark::Object(p)) | Qualifier::Farthest(Landmark::Object(p)) => {
            missing_class(scene, p)
        }
        Qualifier::Between(a, b) => missing_class(scene, a).or_else(|| missing_class(scene, b)),
        _ => None,
    })
}

#[cfg(test)]
mod tests;
