//! The generic bodies of the kernels, instantiated per path by `path!` in `mod.rs`.

use super::*;

/// RPN's reference parts of every object, `[unit][object]` (`w.rpn_ref_t`), computed with the
/// objects across the lanes: each number is `Net::reference_with`'s (the same multiply-adds
/// in the same order), and the padding objects are zeros.
#[inline(always)]
pub fn references<S: Simd>(s: S, e: &Engine, boxes: &[BoxXywh], w: &mut Work) {
    let (lanes, padded) = (S::LANES, w.padded);
    // The blocks past the objects' last one (the padding to [`MAX_LANES`] on a narrower
    // path) are read by no block of pairs: zeros.
    let used = boxes.len().div_ceil(lanes) * lanes;
    if used < padded {
        for row in w.rpn_ref_t.chunks_exact_mut(padded) {
            row[used..].fill(0.0);
        }
    }
    for k0 in (0..used).step_by(lanes) {
        // The block's coordinates, one vector per coordinate (zeros past the last object).
        let mut xs = [[0.0f32; MAX_LANES]; 4];
        for (l, bx) in boxes.iter().skip(k0).take(lanes).enumerate() {
            for (c, x) in xs.iter_mut().enumerate() {
                x[l] = bx[c];
            }
        }
        let xv = [
            s.load(&xs[0]),
            s.load(&xs[1]),
            s.load(&xs[2]),
            s.load(&xs[3]),
        ];
        let units = w.rpn_ref_t.chunks_exact_mut(padded);
        for (row, wu) in units.zip(&e.rpn.reference_rows) {
            let mut acc = s.splat(0.0);
            for (x, wc) in xv.iter().zip(wu) {
                acc = s.madd(s.splat(*wc), *x, acc);
            }
            s.store(acc, &mut row[k0..]);
        }
    }
}

/// RIN's reference parts, computed when RIN is first asked for in a scene (the checked
/// speaker rarely asks).
#[inline(always)]
pub fn rin_references<S: Simd>(s: S, e: &Engine, boxes: &[BoxXywh], w: &mut Work) {
    let b = e.rin.width;
    for (k, bx) in boxes.iter().enumerate() {
        e.rin
            .reference_with(s, bx, &mut w.rin_ref[k * b..(k + 1) * b]);
    }
    w.rin_ready = true;
}

/// Writes `pre[unit][lane] = t_rows[t_idx[lane]][unit] + r_rows[r_idx[lane]][unit]`, with
/// ReLU applied when `relu` (as `net::activate` would after): each lane's sums in vectors of
/// units, written transposed. With `relu`, returns the units above zero in some lane
/// ([`Live`], for [`Net::eval`]).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn fill_pairs<S: Simd>(
    s: S,
    pre: &mut [f32],
    relu: bool,
    width: usize,
    t_idx: &[usize; MAX_LANES],
    t_rows: &[f32],
    r_idx: &[usize; MAX_LANES],
    r_rows: &[f32],
) -> Live {
    let lanes = S::LANES;
    let whole = width / lanes * lanes;
    let mut live = 0u64;
    let (mut t, mut r): ([&[f32]; MAX_LANES], [&[f32]; MAX_LANES]) =
        ([&[]; MAX_LANES], [&[]; MAX_LANES]);
    for l in 0..lanes {
        t[l] = &t_rows[t_idx[l] * width..(t_idx[l] + 1) * width];
        r[l] = &r_rows[r_idx[l] * width..(r_idx[l] + 1) * width];
    }
    let zero = s.splat(0.0);
    let mut rows = [zero; MAX_LANES];
    for k0 in (0..whole).step_by(lanes) {
        for (l, row) in rows.iter_mut().enumerate().take(lanes) {
            let v = s.add(s.load(&t[l][k0..]), s.load(&r[l][k0..]));
            *row = if relu { s.max(v, zero) } else { v };
        }
        if relu && k0 < 64 {
            // Units k0.. above zero in some lane: the lanes' largest, compared once.
            let most = rows[1..lanes].iter().fold(rows[0], |m, v| s.max(m, *v));
            live |= u64::from(s.gt_mask(most, zero)) << k0;
        }
        s.store_transposed(&rows[..lanes], &mut pre[k0 * lanes..], lanes);
    }
    for l in 0..lanes {
        for k in whole..width {
            let v = t[l][k] + r[l][k];
            // `Simd::max(v, 0)`: 0 unless v is greater (so for NaN too).
            pre[k * lanes + l] = if !relu || v > 0.0 { v } else { 0.0 };
            if k < 64 && v > 0.0 {
                live |= 1 << k;
            }
        }
    }
    (relu && width <= 64).then_some(live)
}

/// Called through [`Engine::candidates`], which has checked the subject and prepared
/// `w` for `boxes`.
#[inline(always)]
pub fn candidates<S: Simd>(
    s: S,
    e: &Engine,
    boxes: &[BoxXywh],
    w: &mut Work,
    q: Query,
    out: &mut Vec<Candidate>,
) {
    let start = out.len();
    for_blocks(s, e, boxes, w, q.subject, &mut Pushed { q, out });
    let i = q.subject;
    let n = boxes.len();
    if q.scored {
        // RIN's target parts for the relations found only.
        let found = out[start..]
            .iter()
            .fold(0u8, |m, c| m | (1 << c.relation.index()));
        rin_targets(s, e, &boxes[i], found, w);
        score_packed(s, e, w, i, n, &mut out[start..]);
    }
}

/// What is done with each block of a subject's presences ([`for_blocks`]). A trait, not a
/// closure: a closure would be compiled apart from the path's target features, out of line.
trait Blocks {
    /// The presences `p` (`[relation][lane]`) against references `j0..j0 + LANES`.
    fn block<S: Simd>(&mut self, s: S, p: &[f32], j0: usize, n: usize);
}

/// The candidates of a query, pushed.
struct Pushed<'a> {
    q: Query,
    out: &'a mut Vec<Candidate>,
}

impl Blocks for Pushed<'_> {
    #[inline(always)]
    fn block<S: Simd>(&mut self, s: S, p: &[f32], j0: usize, n: usize) {
        push_block(s, p, j0, n, self.q, self.out)
    }
}

/// The references of a query, as sets by relation.
struct Sets<'a> {
    q: Query,
    sets: &'a mut RefSets,
}

impl Blocks for Sets<'_> {
    #[inline(always)]
    fn block<S: Simd>(&mut self, s: S, p: &[f32], j0: usize, n: usize) {
        for (r, &m) in passing(s, p, j0, n, self.q).iter().enumerate() {
            if m != 0 {
                self.sets.add(r, j0, u64::from(m));
            }
        }
    }
}

/// Gives `f` subject `i`'s presences against references `j0..j0 + LANES`, for every block
/// of them in order: from its kept row ([`row`]) or computed block by block (the pair (i, i)
/// and the padding are computed and dropped: the first layer is one vector add per unit).
#[inline(always)]
fn for_blocks<S: Simd>(
    s: S,
    e: &Engine,
    boxes: &[BoxXywh],
    w: &mut Work,
    i: usize,
    f: &mut impl Blocks,
) {
    let (n, lanes) = (boxes.len(), S::LANES);
    if row(s, e, boxes, w, i) {
        for (k, p) in w.rows[i].chunks_exact(COUNT * lanes).enumerate() {
            f.block(s, p, k * lanes, n);
        }
    } else {
        e.rpn.target_with(s, &boxes[i], 0, &mut w.rpn_target);
        for j0 in (0..n).step_by(lanes) {
            f.block(s, row_block(s, e, w, j0), j0, n);
        }
    }
}

/// Called through [`Engine::reference_sets`], which has checked the subject, cleared `sets`
/// and prepared `w` for `boxes`.
#[inline(always)]
pub fn reference_sets<S: Simd>(
    s: S,
    e: &Engine,
    boxes: &[BoxXywh],
    w: &mut Work,
    q: Query,
    sets: &mut RefSets,
) {
    for_blocks(s, e, boxes, w, q.subject, &mut Sets { q, sets });
}

/// RIN's target parts of subject box `bx` for each relation in `mask`, into `w.rin_target`
/// (row r for relation r).
#[inline(always)]
fn rin_targets<S: Simd>(s: S, e: &Engine, bx: &BoxXywh, mask: u8, w: &mut Work) {
    let b = e.rin.width;
    for r in Relation::ALL {
        if mask & (1 << r.index()) != 0 {
            let dst = &mut w.rin_target[r.index() * b..(r.index() + 1) * b];
            e.rin.target_with(s, bx, r.index(), dst);
        }
    }
}

/// Per relation r (of `q.mask`; 0 for the others), the lanes of references `j0..j0 + LANES`
/// (below `n`, not the subject) whose presence in `p` (`[relation][lane]`, as [`row_block`]
/// gives them) is above the threshold: one vector compare per relation.
#[inline(always)]
fn passing<S: Simd>(s: S, p: &[f32], j0: usize, n: usize, q: Query) -> [u32; COUNT] {
    let lanes = S::LANES;
    let used = lanes.min(n - j0);
    // The lanes that are references: below n, and not the subject.
    let mut refs = (1u32 << used) - 1;
    if (j0..j0 + used).contains(&q.subject) {
        refs &= !(1 << (q.subject - j0));
    }
    let th = s.splat(q.threshold);
    let mut m = [0u32; COUNT];
    for (r, m) in m.iter_mut().enumerate() {
        if q.mask & (1 << r) != 0 {
            *m = s.gt_mask(s.load(&p[r * lanes..]), th) & refs;
        }
    }
    m
}

/// The candidates of `q.subject` among references `j0..j0 + LANES` (below `n`), from their
/// presences `p` (`[relation][lane]`, as [`row_block`] gives them), in order of reference,
/// then relation.
#[inline(always)]
fn push_block<S: Simd>(s: S, p: &[f32], j0: usize, n: usize, q: Query, out: &mut Vec<Candidate>) {
    let lanes = S::LANES;
    // Bit r of `by_lane[l]`: relation r is a candidate with reference j0 + l.
    let mut by_lane = [0u8; MAX_LANES];
    let mut any = 0u32;
    for (r, &m) in passing(s, p, j0, n, q).iter().enumerate() {
        any |= m;
        let mut m = m;
        while m != 0 {
            by_lane[m.trailing_zeros() as usize] |= 1 << r;
            m &= m - 1;
        }
    }
    // Room for the most this block gives: one growth per block at most.
    out.reserve(any.count_ones() as usize * COUNT);
    while any != 0 {
        let l = any.trailing_zeros() as usize;
        any &= any - 1;
        let mut rels = by_lane[l];
        while rels != 0 {
            let r = rels.trailing_zeros() as usize;
            rels &= rels - 1;
            out.push(Candidate {
                relation: Relation::ALL[r],
                reference: j0 + l,
                presence: p[r * lanes + l],
                informativeness: f32::NAN,
            });
        }
    }
}

/// RIN for `cands` of subject `i` (of `n` objects), whose `rin_target` rows `w` holds, in
/// packed blocks. Where rows are kept ([`row`]) each score is kept in `w.scores` once
/// computed, and only those not yet known are computed (a lane's number does not depend on
/// the block it is computed in).
#[inline(always)]
fn score_packed<S: Simd>(
    s: S,
    e: &Engine,
    w: &mut Work,
    i: usize,
    n: usize,
    cands: &mut [Candidate],
) {
    let lanes = S::LANES;
    let at = |c: &Candidate| c.reference * COUNT + c.relation.index();
    let first = w.scores.get(i).map(Vec::is_empty).filter(|_| w.again);
    if first != Some(false) {
        // Nothing of this subject known (or nothing kept): every candidate in place.
        for block in cands.chunks_mut(lanes) {
            let v = rin_block(s, e, w, block);
            for (cand, v) in block.iter_mut().zip(v) {
                cand.informativeness = v;
            }
        }
        if let Some(row) = w.scores.get_mut(i).filter(|_| w.again) {
            row.resize(n * COUNT, f32::NAN);
            for c in cands.iter() {
                row[at(c)] = c.informativeness;
            }
        }
        return;
    }
    let mut todo: Vec<Candidate> = Vec::new();
    for c in cands.iter_mut() {
        c.informativeness = w.scores[i][at(c)];
        if c.informativeness.is_nan() {
            todo.push(*c);
        }
    }
    for block in todo.chunks(lanes) {
        let v = rin_block(s, e, w, block);
        for (c, v) in block.iter().zip(v) {
            w.scores[i][at(c)] = v;
        }
    }
    if !todo.is_empty() {
        for c in cands.iter_mut() {
            c.informativeness = w.scores[i][at(c)];
        }
    }
}

/// RIN for up to `LANES` candidates of the subject whose `rin_target` rows `w` holds.
#[inline(always)]
fn rin_block<S: Simd>(s: S, e: &Engine, w: &mut Work, block: &[Candidate]) -> [f32; MAX_LANES] {
    let (lanes, used) = (S::LANES, block.len());
    let mut rel = [0usize; MAX_LANES];
    let mut refs = [0usize; MAX_LANES];
    for l in 0..lanes {
        let c = &block[if l < used { l } else { 0 }];
        rel[l] = c.relation.index();
        refs[l] = c.reference;
    }
    let c = if by_pair::applies(&e.rin, lanes) {
        let (t, r, net) = (&w.rin_target, &w.rin_ref, &e.rin);
        let h = net.width / 2;
        let scratch = &mut w.scratch;
        // The paper's size spelled out, so that its call is compiled for it (as
        // `Net::tail_layers` does for each layer).
        match h {
            32 => by_pair::first_two(s, net, 32, scratch, &rel, t, &refs, r, used),
            _ => by_pair::first_two(s, net, h, scratch, &rel, t, &refs, r, used),
        }
        net.eval_after(s, scratch, 1)
    } else {
        let pre = &mut w.scratch[..e.rin.width * lanes];
        let relu = e.rin.first_is_relu();
        let live = fill_pairs(
            s,
            pre,
            relu,
            e.rin.width,
            &rel,
            &w.rin_target,
            &refs,
            &w.rin_ref,
        );
        e.rin.eval(s, &mut w.scratch, relu, live)
    };
    let mut v = [0.0; MAX_LANES];
    v[..used].copy_from_slice(&c[..used]);
    v
}

/// RIN for candidates of subject `i` listed earlier without scores.
#[inline(always)]
pub fn score<S: Simd>(
    s: S,
    e: &Engine,
    boxes: &[BoxXywh],
    w: &mut Work,
    i: usize,
    cands: &mut [Candidate],
) {
    let mask = cands.iter().fold(0u8, |m, c| m | (1 << c.relation.index()));
    rin_targets(s, e, &boxes[i], mask, w);
    score_packed(s, e, w, i, boxes.len(), cands);
}

/// Writes `w.rpn_target`'s presences with references `j0..j0 + LANES` into `p` as
/// `[relation][lane]` (the first layer one vector add per unit, from the transposed parts).
#[inline(always)]
fn row_block<'a, S: Simd>(s: S, e: &Engine, w: &'a mut Work, j0: usize) -> &'a [f32] {
    let lanes = S::LANES;
    let pre = &mut w.scratch[..e.rpn.width * lanes];
    let relu = e.rpn.first_is_relu();
    // Unit u's references j0..j0 + LANES (j0 is a multiple of LANES below `padded`).
    let units = w.rpn_ref_t.chunks_exact(w.padded);
    let rows = pre.chunks_exact_mut(lanes).zip(&w.rpn_target).zip(units);
    if relu {
        let zero = s.splat(0.0);
        for ((row, t), unit) in rows {
            s.store(s.max(s.add(s.splat(*t), s.load(&unit[j0..])), zero), row);
        }
    } else {
        for ((row, t), unit) in rows {
            s.store(s.add(s.splat(*t), s.load(&unit[j0..])), row);
        }
    }
    e.rpn.eval(s, &mut w.scratch, relu, None)
}

/// Subject `i`'s row of presences in `w.rows[i]`, computed by blocks of consecutive
/// references (as [`candidates`] computes them) unless it was before, and kept as the blocks
/// are (`[block][relation][lane]`); false when rows are not kept: a scene too big
/// ([`super::ROW_OBJECTS`]), or not asked for again since it was prepared.
#[inline(always)]
fn row<S: Simd>(s: S, e: &Engine, boxes: &[BoxXywh], w: &mut Work, i: usize) -> bool {
    if i >= w.rows.len() || !w.again {
        return false;
    }
    if w.rows[i].is_empty() {
        let (n, lanes) = (boxes.len(), S::LANES);
        e.rpn.target_with(s, &boxes[i], 0, &mut w.rpn_target);
        let mut row = std::mem::take(&mut w.rows[i]);
        for j0 in (0..n).step_by(lanes) {
            row.extend_from_slice(&row_block(s, e, w, j0)[..COUNT * lanes]);
        }
        w.rows[i] = row;
    }
    true
}

/// p(r | i, j) for every relation from subject i's kept row ([`row`]).
#[inline(always)]
fn from_row(row: &[f32], lanes: usize, j: usize) -> [f32; COUNT] {
    lane_of(&row[(j / lanes) * COUNT * lanes..], lanes, j % lanes)
}

/// Lane `l`'s presences in a block stored `[relation][lane]`.
#[inline(always)]
fn lane_of(p: &[f32], lanes: usize, l: usize) -> [f32; COUNT] {
    let mut v = [0.0; COUNT];
    for (r, x) in v.iter_mut().enumerate() {
        *x = p[r * lanes + l];
    }
    v
}

/// RPN on `pairs`. A run of at least `LANES` consecutive pairs with one subject (as the
/// checked speaker asks: a class member against every other object) is read from the
/// subject's row, computed by blocks of consecutive references as [`candidates`] does and
/// kept ([`row`]); so is any pair of a subject whose row is kept; other pairs are gathered
/// into blocks.
/// Both give the same bits (the first layer's sum is the same two numbers either way).
#[inline(always)]
pub fn presence_of<S: Simd>(
    s: S,
    e: &Engine,
    boxes: &[BoxXywh],
    w: &mut Work,
    pairs: &[(usize, usize)],
    out: &mut Vec<[f32; COUNT]>,
) {
    let (a, lanes) = (e.rpn.width, S::LANES);
    let base = out.len();
    out.resize(base + pairs.len(), [0.0; COUNT]);
    let mut rest: Vec<usize> = Vec::new();
    let mut k = 0;
    while k < pairs.len() {
        let i = pairs[k].0;
        let end = k + pairs[k..].iter().take_while(|p| p.0 == i).count();
        let kept = w.rows.get(i).is_some_and(|r| !r.is_empty());
        if kept || (end - k >= lanes && row(s, e, boxes, w, i)) {
            for (slot, &(_, j)) in out[base + k..base + end].iter_mut().zip(&pairs[k..end]) {
                *slot = from_row(&w.rows[i], lanes, j);
            }
            k = end;
            continue;
        }
        if end - k < lanes {
            rest.extend(k..end);
            k = end;
            continue;
        }
        e.rpn.target_with(s, &boxes[i], 0, &mut w.rpn_target);
        let mut block = usize::MAX;
        let mut rows = [[0.0f32; COUNT]; MAX_LANES];
        for (slot, &(_, j)) in out[base + k..base + end].iter_mut().zip(&pairs[k..end]) {
            if j / lanes != block {
                block = j / lanes;
                let p = row_block(s, e, w, block * lanes);
                for (l, row) in rows.iter_mut().enumerate().take(lanes) {
                    *row = lane_of(p, lanes, l);
                }
            }
            *slot = rows[j % lanes];
        }
        k = end;
    }
    for block in rest.chunks(lanes) {
        let used = block.len();
        let mut refs = [0usize; MAX_LANES];
        for l in 0..lanes {
            let (i, j) = pairs[block[if l < used { l } else { 0 }]];
            refs[l] = j;
            let dst = &mut w.lane_targets[l * a..(l + 1) * a];
            e.rpn.target_with(s, &boxes[i], 0, dst);
        }
        // The first layer's sums, each reference's part read from the transposed table.
        let pre = &mut w.scratch[..a * lanes];
        for (l, t) in w.lane_targets.chunks_exact(a).take(lanes).enumerate() {
            for (k, (tv, unit)) in t.iter().zip(w.rpn_ref_t.chunks_exact(w.padded)).enumerate() {
                pre[k * lanes + l] = tv + unit[refs[l]];
            }
        }
        let p = e.rpn.eval(s, &mut w.scratch, false, None);
        for (l, &k) in block.iter().enumerate() {
            out[base + k] = lane_of(p, lanes, l);
        }
    }
}
