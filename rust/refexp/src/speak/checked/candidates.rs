//! The checked speaker's candidates: positions, one relation, next to, between, to you, two
//! relations, and how each reference is said so that it is clear on its own.

use super::*;
use crate::listen::position::{middle_in, position_in};
use crate::listen::proximity::between_holds;

impl<N: Networks> Speech<'_, N> {
    /// The axes positions are said along in this layout.
    pub(super) fn axes(&self) -> &'static [Axis] {
        match (self.opts.view.layout, self.scene.depth().is_some()) {
            (Layout::Table, _) => &[Axis::X, Axis::Depth, Axis::Size],
            (Layout::Image, true) => &[Axis::X, Axis::Y, Axis::Depth, Axis::Size],
            (Layout::Image, false) => &[Axis::X, Axis::Y, Axis::Size],
        }
    }

    /// How `v` is said as a reference so that it is clear on its own: Some(None) when it is
    /// the only object of its class, Some(qualifier) when a position among its class singles
    /// it out for both listeners, None when nothing does.
    pub(super) fn clear_reference(&self, v: usize) -> ClearReference {
        if let Some(&Some(q)) = self.clear.borrow().get(v) {
            return q;
        }
        let q = self.find_clear_reference(v);
        let mut clear = self.clear.borrow_mut();
        if clear.is_empty() {
            clear.resize(self.scene.len(), None);
        }
        clear[v] = Some(q);
        q
    }

    pub(super) fn find_clear_reference(&self, v: usize) -> ClearReference {
        let class = self.ear.members(Some(self.key(v)));
        if class.len() == 1 {
            return Some(None);
        }
        for &axis in self.axes() {
            for from_end in [false, true] {
                let rank = self.rank(v, axis, from_end);
                let (q, style) = if rank == 0 {
                    // "the leftmost book" among more than two; "the front book", "the
                    // bottom book" along the other axes.
                    let style = if class.len() > 2 && matches!(axis, Axis::X | Axis::Size) {
                        Style::Superlative
                    } else {
                        Style::Adjective
                    };
                    (
                        Qualifier::Position(
                            Position {
                                axis,
                                from_end,
                                rank,
                            },
                            None,
                        ),
                        style,
                    )
                } else if class.len() == 3 && rank == 1 && axis == Axis::X && !from_end {
                    (Qualifier::Middle(axis), Style::Middle)
                } else {
                    continue;
                };
                // The strict listener first, on the class's order (the ear's): unless it takes
                // `v` alone, the words cannot pass.
                let order = self.ear.order(Some(self.scene.class(v)), axis);
                let strict = match q {
                    Qualifier::Middle(_) => middle_in(class, &order).1,
                    _ => {
                        position_in(
                            class,
                            &order,
                            Position {
                                axis,
                                from_end,
                                rank,
                            },
                        )
                        .1
                    }
                };
                let scores: Vec<(usize, f32)> = class.iter().copied().zip(strict).collect();
                if referent(&scores, 0.0) != Some(v) {
                    continue;
                }
                let s = self
                    .ear
                    .hear_in(self.scene.class(v), std::slice::from_ref(&q), true);
                if cfg!(debug_assertions) {
                    assert_eq!(s, self.ear.hear(&Phrase::of(self.key(v), vec![q.clone()])));
                    assert_eq!(s.strict, scores, "the strict verdict on a reference");
                }
                if s.verdict(v, self.opts.min_lead).0 {
                    return Some(Some((
                        Position {
                            axis,
                            from_end,
                            rank,
                        },
                        style,
                    )));
                }
            }
        }
        None
    }

    /// The rank of `o` among the objects of its class along `axis`, counted from the end
    /// `from_end` says ([`crate::listen::position::rank_of`], from the ear's orders).
    pub(super) fn rank(&self, o: usize, axis: Axis, from_end: bool) -> usize {
        let order = self.ear.order(Some(self.scene.class(o)), axis);
        let at = order.iter().position(|e| e.0 == o).unwrap_or(0);
        if from_end {
            order.len() - 1 - at
        } else {
            at
        }
    }

    pub(super) fn positions(&self, t: usize, out: &mut Vec<Expression>) {
        let n = self.members.len();
        for &axis in self.axes() {
            // Counted from the start; from the end it is the mirror place of the same order.
            let first = self.rank(t, axis, false);
            for from_end in [false, true] {
                let rank = if from_end { n - 1 - first } else { first };
                let style = match rank {
                    0 if n == 2 => Style::Adjective,
                    // "the leftmost cup", "the biggest cup"; but "the cup at the bottom", not
                    // "bottommost".
                    0 if matches!(axis, Axis::X | Axis::Size) => Style::Superlative,
                    _ if axis == Axis::Size => continue,
                    1 if n == 3 && axis == Axis::X && !from_end => Style::Middle,
                    r if r <= MAX_RANK => Style::Trailing,
                    _ => continue,
                };
                let mut e = self.base(t, Form::Position);
                e.position = Some(Position {
                    axis,
                    from_end,
                    rank,
                });
                e.style = style;
                out.push(e);
            }
        }
    }

    /// Words in object `o`'s label (every object's counted once, when first asked).
    fn label_words(&self, o: usize) -> usize {
        let scene = self.scene;
        self.label_words.get_or_init(|| {
            (0..scene.len())
                .map(|v| word_count(scene.label(v)))
                .collect()
        })[o]
    }

    /// The fewest words reference `v` is said in after "the": its label's, and when its
    /// class has other members at least one more (the qualifier that makes it clear, "the
    /// left book").
    fn reference_words(&self, v: usize) -> usize {
        self.label_words(v) + usize::from(self.scene.members(self.scene.class(v)).len() > 1)
    }

    /// A lower bound on the words of every candidate of `t` but the positions, from the
    /// labels alone (no presence is needed):
    /// * one relation, "the <t> <relation> the <v>": the shortest relation phrase of the
    ///   layout, and the shortest reference ([`Speech::reference_words`]);
    /// * next to, "the <t> next to the <v>", with the shortest reference of another class;
    ///   "between" has one word and one reference more, so never fewer;
    /// * to you, where it is said: its words;
    /// * two relations are longer than one.
    pub(super) fn least_other(&self, t: usize) -> usize {
        let scene = self.scene;
        let own = scene.class(t);
        let (mut any, mut other) = (usize::MAX, usize::MAX);
        for v in (0..scene.len()).filter(|&v| v != t) {
            let words = self.reference_words(v);
            any = any.min(words);
            if scene.class(v) != own {
                other = other.min(words);
            }
        }
        let phrase = Relation::ALL
            .into_iter()
            .filter(|&r| self.said_in_layout(r))
            .map(phrase_words)
            .min()
            .unwrap_or(1);
        let label = self.label_words(t);
        let mut least = (2 + label + phrase).saturating_add(any);
        least = least.min((4 + label).saturating_add(other));
        let mut you = Vec::new();
        self.to_you(t, &mut you);
        for slot in &you {
            if let Slot::Made(Some(e)) = slot {
                least = least.min(e.word_count(scene));
            }
        }
        least
    }

    /// The pending candidate `spec` made: its references said clearly, or None when one
    /// cannot be.
    pub(super) fn make(&self, t: usize, spec: Spec) -> Option<Expression> {
        let e = match spec {
            Spec::Relation { r, v, presence } => {
                let q = self.clear_reference(v)?;
                let mut e = self.base(t, Form::Relation);
                e.relations = vec![r];
                e.references = vec![v];
                e.reference = Some(v);
                e.qualifiers = vec![q];
                e.presence = Some(presence);
                e
            }
            Spec::NextTo(v) => {
                let q = self.clear_reference(v)?;
                let mut e = self.base(t, Form::NextTo);
                e.references = vec![v];
                e.reference = Some(v);
                e.qualifiers = vec![q];
                e
            }
            Spec::Between(a, b) => {
                let (qa, qb) = (self.clear_reference(a)?, self.clear_reference(b)?);
                let mut e = self.base(t, Form::Between);
                e.references = vec![a, b];
                e.reference = Some(a);
                e.qualifiers = vec![qa, qb];
                e
            }
        };
        Some(e)
    }

    /// Whether relation `r` is said in this layout: on a table top neither "on top of" nor
    /// "at the bottom of" (the image's vertical is depth there).
    fn said_in_layout(&self, r: Relation) -> bool {
        self.opts.view.layout != Layout::Table
            || !matches!(r, Relation::OnTopOf | Relation::AtBottomOf)
    }

    /// One-relation candidates, and for each its slot and the target's soft fit (for
    /// pairing).
    pub(super) fn relations(
        &self,
        t: usize,
        dist: &[f32],
        out: &mut Vec<Slot>,
    ) -> Vec<(usize, f32)> {
        let (scene, opts) = (self.scene, self.opts);
        let mut fits = Vec::new();
        // The target's row of presences and nearness, once (each is read per relation).
        let heard: Vec<[f32; COUNT]> = (0..scene.len()).map(|v| self.heard(t, v)).collect();
        let near: Vec<f32> = dist.iter().map(|d| (-d / opts.sigma).exp()).collect();
        // The relations some reference has at all: the others are skipped class by class.
        let some = heard.iter().fold(0u8, |m, p| {
            (0..COUNT).fold(m, |m, r| m | (u8::from(p[r] > opts.threshold) << r))
        });
        for c in 0..scene.names().len() as u32 {
            let class = self.ear.class_members(c);
            let others = || class.iter().copied().filter(|&v| v != t);
            for r in Relation::ALL {
                if some & (1 << r.index()) == 0 || !self.said_in_layout(r) {
                    continue;
                }
                if !others().any(|v| heard[v][r.index()] > opts.threshold) {
                    continue;
                }
                // The reference that grounds the target best.
                let Some((v, fit)) = others()
                    .map(|v| (v, fitted(heard[v][r.index()]) * near[v]))
                    .filter(|x| x.1 > 0.0)
                    .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
                else {
                    continue;
                };
                // "the <t> <relation> the <v>"
                let least = 2 + self.label_words(t) + phrase_words(r) + self.reference_words(v);
                fits.push((out.len(), fit));
                let presence = heard[v][r.index()];
                out.push(Slot::Pending {
                    least,
                    spec: Spec::Relation { r, v, presence },
                });
            }
        }
        fits
    }

    /// "next to" the object of each other class nearest `t` (`dist`: each object's distance
    /// to `t`), by class; the first of equally near ones.
    pub(super) fn next_to(&self, t: usize, dist: &[f32], out: &mut Vec<Slot>) {
        let scene = self.scene;
        let mut nearest: Vec<Option<usize>> = vec![None; scene.names().len()];
        for (v, &c) in scene.classes().iter().enumerate() {
            let n = &mut nearest[c as usize];
            if n.is_none_or(|u| dist[v].total_cmp(&dist[u]).is_lt()) {
                *n = Some(v);
            }
        }
        let own = scene.class(t) as usize;
        for (c, v) in nearest.into_iter().enumerate() {
            let Some(v) = v.filter(|_| c != own) else {
                continue;
            };
            // "the <t> next to the <v>"
            let least = 4 + self.label_words(t) + self.reference_words(v);
            out.push(Slot::Pending {
                least,
                spec: Spec::NextTo(v),
            });
        }
    }

    /// "between" pairs of the [`BETWEEN_POOL`] objects of other classes nearest `t`
    /// (`dist`: each object's distance to `t`; the first of equally near ones) that `t` lies
    /// between by the rule.
    pub(super) fn betweens(&self, t: usize, dist: &[f32], out: &mut Vec<Slot>) {
        let scene = self.scene;
        let closer = |a: &usize, b: &usize| dist[*a].total_cmp(&dist[*b]).then(a.cmp(b));
        // The pool, nearest first, by insertion: a total order, so the same objects in the
        // same order as sorting them all.
        let mut near: Vec<usize> = Vec::with_capacity(BETWEEN_POOL + 1);
        for v in (0..scene.len()).filter(|&v| scene.class(v) != scene.class(t)) {
            if near.len() == BETWEEN_POOL && near.last().is_some_and(|l| closer(&v, l).is_gt()) {
                continue;
            }
            let at = near.partition_point(|u| closer(u, &v).is_lt());
            near.insert(at, v);
            near.truncate(BETWEEN_POOL);
        }
        for (i, &a) in near.iter().enumerate() {
            for &b in &near[i + 1..] {
                if !between_holds(scene, t, &[a], &[b]) {
                    continue;
                }
                // "the <t> between the <a> and the <b>"
                let least =
                    5 + self.label_words(t) + self.reference_words(a) + self.reference_words(b);
                out.push(Slot::Pending {
                    least,
                    spec: Spec::Between(a, b),
                });
            }
        }
    }

    pub(super) fn to_you(&self, t: usize, out: &mut Vec<Slot>) {
        if self.opts.view.layout == Layout::Image && self.scene.depth().is_none() {
            return;
        }
        for nearest in [true, false] {
            let mut e = self.base(t, Form::ToYou);
            e.nearest = Some(nearest);
            out.push(Slot::Made(Some(e)));
        }
    }

    /// Two-relation candidates from the one-relation ones (indices into `ones`, with their
    /// fit) that fit the target best; only those the strict listener takes for the target
    /// alone (no other can pass).
    pub(super) fn pairs(
        &self,
        t: usize,
        ones: &[Said],
        fits: &[(usize, f32)],
        out: &mut Vec<Said>,
    ) {
        let mut pool = fits.to_vec();
        pool.sort_by(|a, b| b.1.total_cmp(&a.1));
        pool.truncate(PAIR_POOL);
        for (i, &(a, _)) in pool.iter().enumerate() {
            for &(b, _) in &pool[i + 1..] {
                let (x, y) = (&ones[a].e, &ones[b].e);
                let (rx, ry) = (x.relations[0], y.relations[0]);
                let (cx, cy) = (
                    self.scene.class(x.references[0]),
                    self.scene.class(y.references[0]),
                );
                if cx == cy && opposite(rx, ry) {
                    continue;
                }
                // Only those that pass count: not even made when the strict listener cannot
                // take them for the target alone.
                if !self.rules_alone(t, &[(rx, x.references[0]), (ry, y.references[0])]) {
                    continue;
                }
                let mut e = self.base(t, Form::Relations);
                e.relations = vec![rx, ry];
                e.references = vec![x.references[0], y.references[0]];
                e.reference = Some(x.references[0]);
                e.qualifiers = vec![x.qualifiers[0], y.qualifiers[0]];
                e.presence = Some(x.presence.unwrap_or(0.0).min(y.presence.unwrap_or(0.0)));
                out.push(self.hear(t, e));
            }
        }
    }
}

/// The words of relation `r`'s phrase ("behind": one; "to the left of": four).
fn phrase_words(r: Relation) -> usize {
    word_count(r.phrase())
}

/// Whether two relations pull opposite ways (left and right, on top and at the bottom, in
/// front and behind).
fn opposite(a: Relation, b: Relation) -> bool {
    use Relation::*;
    matches!(
        (a, b),
        (LeftOf, RightOf)
            | (RightOf, LeftOf)
            | (OnTopOf, AtBottomOf)
            | (AtBottomOf, OnTopOf)
            | (InFrontOf, Behind)
            | (Behind, InFrontOf)
    )
}
