//! The kernels' tests: working memory, the paths' numbers, kept rows and scores.

use super::*;
use crate::nets::{Networks, RefSets};

#[test]
fn working_memory_grows_by_400_bytes_per_object_with_the_papers_sizes() {
    let m = crate::nets::model::tests::toy_model();
    let boxes = crate::nets::model::tests::random_boxes(64, 1);
    let e = m.engine();
    let small = e.work_on(Isa::Portable, &boxes[..32]).bytes();
    let large = e.work_on(Isa::Portable, &boxes).bytes();
    assert_eq!((large - small) / 32, 400);
}
use crate::nets::kernel::simd::exp;

/// Runs `check` on every path this CPU has (the portable one always).
macro_rules! on_every_path {
    ($check:ident) => {{
        $check(Portable);
        #[cfg(target_arch = "x86_64")]
        {
            if let Some(t) = isa::avx2::Avx2::new() {
                $check(t);
            }
            if let Some(t) = isa::avx512::Avx512::new() {
                $check(t);
            }
        }
    }};
}

mod mirrored;

fn exp_of<S: Simd>(s: S, x: f32) -> f32 {
    let mut buf = [0.0f32; MAX_LANES];
    s.store(exp(s, s.splat(x)), &mut buf);
    buf[0]
}

fn check_exp<S: Simd>(s: S) {
    let mut x = -87.0f32;
    while x < 88.0 {
        let want = (x as f64).exp();
        let got = exp_of(s, x) as f64;
        let rel = ((got - want) / want).abs();
        assert!(rel < 3e-7, "exp({x}) = {got}, want {want} (rel {rel})");
        x += 0.0137;
    }
    assert!((0.0..1e-37).contains(&exp_of(s, -1000.0)));
    assert!(exp_of(s, 1000.0).is_finite());
    assert!(exp_of(s, f32::NAN).is_finite());
}

#[test]
fn exp_is_accurate_on_every_path() {
    on_every_path!(check_exp);
}

fn check_gt_mask<S: Simd>(s: S) {
    let vals = [
        f32::NAN,
        -1.0,
        -0.0,
        0.0,
        0.5,
        0.5000001,
        0.4999999,
        f32::INFINITY,
        f32::NEG_INFINITY,
    ];
    let mut a = [0.0f32; MAX_LANES];
    for start in 0..vals.len() {
        for (l, x) in a.iter_mut().enumerate().take(S::LANES) {
            *x = vals[(start + l * 5) % vals.len()];
        }
        for th in [0.5f32, 0.0, -0.0, f32::NAN] {
            let want = (0..S::LANES).fold(0u32, |m, l| m | (u32::from(a[l] > th) << l));
            assert_eq!(s.gt_mask(s.load(&a), s.splat(th)), want, "{a:?} > {th}");
        }
    }
}

fn check_store_transposed<S: Simd>(s: S) {
    let lanes = S::LANES;
    let mut src = [0.0f32; MAX_LANES * MAX_LANES];
    for (k, v) in src.iter_mut().enumerate() {
        *v = k as f32 * 0.5 - 3.0;
    }
    let rows: Vec<S::V> = (0..lanes).map(|l| s.load(&src[l * lanes..])).collect();
    for stride in [lanes, lanes + 3] {
        let mut out = vec![f32::NAN; (lanes - 1) * stride + lanes];
        s.store_transposed(&rows, &mut out, stride);
        for l in 0..lanes {
            for u in 0..lanes {
                assert_eq!(out[u * stride + l], src[l * lanes + u], "lane {l} unit {u}");
            }
        }
    }
}

#[test]
fn store_transposed_transposes_on_every_path() {
    on_every_path!(check_store_transposed);
}

#[test]
fn gt_mask_is_the_scalar_comparison_on_every_path() {
    on_every_path!(check_gt_mask);
}

#[test]
fn memory_of_another_scene_gives_this_scenes_numbers() {
    let model = crate::nets::model::tests::toy_model();
    let e = model.engine();
    let a: Vec<BoxXywh> = (0..7)
        .map(|k| [0.1 * k as f32, 0.3, 0.08, 0.1 + 0.02 * k as f32])
        .collect();
    let b: Vec<BoxXywh> = (0..7)
        .map(|k| [0.05 + 0.11 * k as f32, 0.5, 0.09, 0.2])
        .collect();
    let q = Query::all(2, 0.0, true);
    let fresh = |boxes: &[BoxXywh]| {
        let mut w = e.work(boxes);
        let mut out = Vec::new();
        e.candidates(boxes, &mut w, q, &mut out);
        let mut p = Vec::new();
        e.presence_of(boxes, &mut w, &[(0, 1), (3, 2)], &mut p);
        (out, p)
    };
    // Memory prepared for `a`, asked about `b` (same size) and about a smaller scene.
    for other in [&b[..], &b[..4]] {
        let mut w = e.work(&a);
        let mut out = Vec::new();
        e.candidates(other, &mut w, q, &mut out);
        let mut p = Vec::new();
        e.presence_of(other, &mut w, &[(0, 1), (3, 2)], &mut p);
        assert_eq!((out, p), fresh(other));
    }
}

#[test]
fn memory_of_another_model_gives_this_models_numbers() {
    let (a, b) = (
        crate::nets::model::tests::toy_model(),
        crate::nets::model::tests::toy_model_seeded(777),
    );
    let boxes = crate::nets::model::tests::random_boxes(12, 3);
    let q = Query::all(2, 0.0, true);
    let answer = |e: &Engine, w: &mut Work| {
        let mut out = Vec::new();
        e.candidates(&boxes, w, q, &mut out);
        let mut p = Vec::new();
        e.presence_of(&boxes, w, &[(0, 1), (3, 2)], &mut p);
        (out, p)
    };
    let fresh = answer(b.engine(), &mut b.engine().work(&boxes));
    // Memory prepared by `a` for the same boxes, used by `b`: directly, and through
    // `ensure` (what each call's per-thread memory goes through).
    let mut w = a.engine().work(&boxes);
    assert_eq!(answer(b.engine(), &mut w), fresh);
    let mut w = a.engine().work(&boxes);
    b.engine().ensure(Isa::current(), &boxes, &mut w);
    assert_eq!(answer(b.engine(), &mut w), fresh);
    // The same engine and boxes: kept, with the same numbers.
    b.engine().ensure(Isa::current(), &boxes, &mut w);
    assert_eq!(answer(b.engine(), &mut w), fresh);
}

#[test]
fn kept_rows_give_the_bits_of_a_fresh_computation() {
    let m = crate::nets::model::tests::toy_model();
    let e = m.engine();
    for (n, kept) in [(20, true), (ROW_OBJECTS + 1, false)] {
        let boxes = crate::nets::model::tests::random_boxes(n, 5);
        // Every pair of subject 4 (one run), then single pairs of 4 and of others.
        let row: Vec<(usize, usize)> = (0..n).filter(|&j| j != 4).map(|j| (4, j)).collect();
        let singles = [(4, 1), (7, 4), (0, 2), (4, n - 1)];
        for isa in Isa::available() {
            let fresh = |pairs: &[(usize, usize)]| {
                let mut p = Vec::new();
                e.presence_of(&boxes, &mut e.work_on(isa, &boxes), pairs, &mut p);
                p
            };
            let mut w = e.work_on(isa, &boxes);
            let mut once = Vec::new();
            e.candidates(&boxes, &mut w, Query::all(4, 0.0, true), &mut once);
            // Seen once: nothing kept. Asked for again: kept from then on.
            assert!(w.rows.iter().chain(&w.scores).all(Vec::is_empty));
            e.ensure(isa, &boxes, &mut w);
            let mut first = Vec::new();
            e.candidates(&boxes, &mut w, Query::all(4, 0.0, true), &mut first);
            assert_eq!(first, once);
            assert_eq!(!w.rows[..].is_empty() && !w.rows[4].is_empty(), kept);
            for _ in 0..2 {
                for pairs in [&row[..], &singles[..]] {
                    let mut p = Vec::new();
                    e.presence_of(&boxes, &mut w, pairs, &mut p);
                    assert_eq!(p, fresh(pairs), "{} objects on {}", n, isa.name());
                }
                let mut again = Vec::new();
                e.candidates(&boxes, &mut w, Query::all(4, 0.0, true), &mut again);
                assert_eq!(again, first);
                // Scores asked in another order and in other blocks, kept or fresh.
                let mut some: Vec<Candidate> = first.iter().rev().step_by(3).copied().collect();
                let want = some.clone();
                some.iter_mut().for_each(|c| c.informativeness = f32::NAN);
                let mut fresh_some = some.clone();
                e.score(&boxes, &mut w, 4, &mut some);
                e.score(&boxes, &mut e.work_on(isa, &boxes), 4, &mut fresh_some);
                assert_eq!(some, want);
                assert_eq!(fresh_some, want);
            }
            // Prepared for other boxes: the rows go with the scene.
            let other = crate::nets::model::tests::random_boxes(n, 6);
            e.ensure(isa, &other, &mut w);
            assert!(w.rows.iter().chain(&w.scores).all(Vec::is_empty));
        }
    }
}

#[test]
fn isa_names_round_trip() {
    for i in Isa::ALL {
        assert_eq!(Isa::parse(i.name()), Some(i));
    }
    assert!(Isa::available().contains(&Isa::Portable));
    assert!(Isa::current().supported());
}

#[test]
fn reference_sets_are_the_candidates_references_on_every_path() {
    let m = crate::nets::model::tests::toy_model();
    let e = m.engine();
    // Sets of one word and of several, with rows kept (asked for again) and without (the
    // first time; and a scene too large to keep them).
    for n in [9, 70, ROW_OBJECTS + 3] {
        let boxes = crate::nets::model::tests::random_boxes(n, 8);
        for isa in Isa::available() {
            let mut w = e.work_on(isa, &boxes);
            for again in [false, true] {
                if again {
                    e.ensure(isa, &boxes, &mut w);
                }
                for (subject, mask, th) in
                    [(0, 0b11_1111, 0.5), (n - 1, 0b10_0101, 0.3), (5, 0, 0.5)]
                {
                    let q = Query {
                        mask,
                        ..Query::all(subject, th, false)
                    };
                    let mut cands = Vec::new();
                    e.candidates(&boxes, &mut w, q, &mut cands);
                    let mut sets = RefSets::default();
                    e.reference_sets(&boxes, &mut w, q, &mut sets);
                    for r in 0..COUNT {
                        let want: Vec<usize> = cands
                            .iter()
                            .filter(|c| c.relation.index() == r)
                            .map(|c| c.reference)
                            .collect();
                        let got: Vec<usize> = sets.iter(r).collect();
                        assert_eq!(
                            got,
                            want,
                            "n {n}, {}, subject {subject}, relation {r}",
                            isa.name()
                        );
                    }
                    // The default made from the candidates gives the same sets.
                    let s = crate::nets::testnet::scene(&boxes, &vec!["cup"; n]);
                    let mut from_cands = RefSets::default();
                    crate::nets::sets_of_candidates(
                        &m,
                        &mut m.engine().work_on(isa, s.boxes()),
                        &s,
                        q,
                        &mut from_cands,
                    );
                    let mut direct = RefSets::default();
                    m.reference_sets(&mut m.engine().work_on(isa, s.boxes()), &s, q, &mut direct);
                    assert_eq!(from_cands, direct);
                }
            }
        }
    }
}

/// A block of a ReLU's outputs (`[input][lane]`, seeded): the inputs `dead` says zero in
/// every lane, the others above zero in some lanes; and the bits of the inputs above zero.
pub(super) fn relu_block(
    inputs: usize,
    l: usize,
    seed: u32,
    dead: impl Fn(usize) -> bool,
) -> (Vec<f32>, u64) {
    let mut state = seed;
    let mut rnd = || {
        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (state >> 8) as f32 / (1u32 << 24) as f32
    };
    let mut x = vec![0.0f32; inputs * l];
    let mut live = 0u64;
    for k in 0..inputs {
        for lane in 0..l {
            let v = rnd() - 0.4;
            if !dead(k) && v > 0.0 {
                x[k * l + lane] = v;
                live |= 1 << k;
            }
        }
    }
    (x, live)
}

/// A layer's outputs with the inputs zero in every lane passed over, and with every input.
fn check_sparse_layer<S: Simd>(s: S) {
    let m = crate::nets::model::tests::toy_model();
    let e = m.engine();
    let l = S::LANES;
    for layer in [&e.rin.tail[0], &e.rpn.tail[0]] {
        let inputs = layer.inputs;
        // A ReLU's outputs: every third input zero in every lane, others in some lanes.
        let (x, live) = relu_block(inputs, l, 7, |k| k % 3 == 0);
        assert!(live.count_ones() as usize > inputs / 2, "most inputs live");
        let run = |live: Live| {
            let mut y = vec![f32::NAN; layer.padded() * l];
            net::dense(s, layer, inputs, layer.outputs, &x, &mut y, true, live);
            y.iter().map(|v| v.to_bits()).collect::<Vec<u32>>()
        };
        let every = run(None);
        assert_eq!(run(Some(live)), every, "{inputs} inputs");
        // An input marked live that is zero is only more work.
        assert_eq!(run(Some(u64::MAX)), every, "{inputs} inputs, all marked");
        // A live input missed changes the numbers (the check above can fail).
        let first = live.trailing_zeros();
        assert_ne!(run(Some(live & !(1 << first))), every);
    }
}

#[test]
fn layers_passing_over_zero_inputs_give_the_bits_of_every_input_on_every_path() {
    on_every_path!(check_sparse_layer);
}

#[test]
fn mirror_tied_layers_are_found_bit_for_bit() {
    let tied = crate::nets::model::tests::tied_toy_model();
    let e = tied.engine();
    // RPN 32 -> 16 and RIN 64 -> 16 -> 8 are tied; RPN's output layer is tied as the mirror
    // ties the relations, RIN's is not tied.
    let found = |n: &Net| n.tail.iter().map(|l| l.tied.is_some()).collect::<Vec<_>>();
    assert_eq!(found(&e.rpn), [true, false]);
    assert_eq!(found(&e.rin), [true, true, false]);
    let mirrored = |n: &Net| {
        n.tail
            .iter()
            .map(|l| l.mirror.is_some())
            .collect::<Vec<_>>()
    };
    assert_eq!(mirrored(&e.rpn), [false, true]);
    assert_eq!(mirrored(&e.rin), [false, false, false]);
    // RIN's first two layers run pair by pair on the 8-lane paths.
    assert!(by_pair::applies(&e.rin, 8) && !by_pair::applies(&e.rin, 16));
    let plain = crate::nets::model::tests::toy_model();
    let pe = plain.engine();
    assert!(pe.rin.tail.iter().all(|l| l.tied.is_none()));
    assert!(pe.rpn.tail.iter().all(|l| l.mirror.is_none()));
    assert!(!by_pair::applies(&pe.rin, 8));
    // RPN's output layer with one weight of a self-mirrored output off by one ulp: plain.
    let out = &tied.rpn().layers()[2];
    let mut wv: Vec<f32> = (0..out.outputs())
        .flat_map(|r| (0..out.inputs()).map(move |c| (r, c)))
        .map(|(r, c)| out.column(c)[r])
        .collect();
    assert!(mirror_out::MirrorOut::of(out).is_some());
    wv[4 * out.inputs() + 1] = f32::from_bits(wv[4 * out.inputs() + 1].to_bits() + 1);
    let off = crate::nets::mlp::Dense::from_row_major(
        out.outputs(),
        out.inputs(),
        &wv,
        out.bias(),
        out.activation(),
    )
    .unwrap();
    assert!(mirror_out::MirrorOut::of(&off).is_none());
    // One weight off by one ulp: not tied.
    let mlp = tied.rpn();
    let l = &mlp.layers()[1];
    let mut wv: Vec<f32> = (0..l.outputs())
        .flat_map(|r| (0..l.inputs()).map(move |c| (r, c)))
        .map(|(r, c)| l.column(c)[r])
        .collect();
    wv[3] = f32::from_bits(wv[3].to_bits() + 1);
    let off = crate::nets::mlp::Dense::from_row_major(
        l.outputs(),
        l.inputs(),
        &wv,
        l.bias(),
        l.activation(),
    )
    .unwrap();
    assert!(Net::new(
        &Mlp::new(vec![mlp.layers()[0].clone(), off, mlp.layers()[2].clone()]).unwrap(),
        0
    )
    .unwrap()
    .tail[0]
        .tied
        .is_none());
}

#[test]
fn a_tied_layer_whose_sums_overflow_runs_plain() {
    // [[A, B], [B, A]] with A = B = float32's largest: (A + B) / 2 is infinite.
    let big = f32::MAX;
    let l = crate::nets::mlp::Dense::from_row_major(
        2,
        2,
        &[big, big, big, big],
        &[0.0, 0.0],
        crate::nets::mlp::Activation::Relu,
    )
    .unwrap();
    assert!(tied::Tied::of(&l).is_none());
    let fine = crate::nets::mlp::Dense::from_row_major(
        2,
        2,
        &[1.0, 2.0, 2.0, 1.0],
        &[0.0, 0.0],
        crate::nets::mlp::Activation::Relu,
    )
    .unwrap();
    assert!(tied::Tied::of(&fine).is_some());
}

#[test]
fn mirror_tied_networks_give_the_pair_apis_bits_in_describes_blocks_on_every_path() {
    // (Against the plain forward pass: `every_path_matches_the_plain_forward_pass`.)
    let m = crate::nets::model::tests::tied_toy_model();
    let t = crate::nets::model::tests::random_boxes(53, 11);
    for isa in Isa::available() {
        // The describe path (rows by blocks, RIN's candidates with dead units passed over)
        // gives the pair APIs' bits.
        let mut w = m.engine().work_on(isa, &t);
        let mut cands = Vec::new();
        m.engine()
            .candidates(&t, &mut w, Query::all(3, 0.0, true), &mut cands);
        assert!(cands.len() > 20);
        let refs: Vec<BoxXywh> = cands.iter().map(|c| t[c.reference]).collect();
        let subj = vec![t[3]; cands.len()];
        let crels: Vec<Relation> = cands.iter().map(|c| c.relation).collect();
        let mut cp = vec![[0.0; COUNT]; cands.len()];
        let mut cc = vec![0.0; cands.len()];
        m.engine().presence_pairs(isa, &subj, &refs, &mut cp);
        m.engine()
            .informativeness_pairs(isa, &subj, &refs, &crels, &mut cc);
        for (k, cand) in cands.iter().enumerate() {
            assert_eq!(cand.presence, cp[k][cand.relation.index()], "{isa:?} {k}");
            assert_eq!(cand.informativeness, cc[k], "{isa:?} {k}");
        }
    }
}

/// A tied layer on a block: its outputs' halves swap, bit for bit, when its inputs' halves
/// do; and the input pairs zero in every lane passed over change no bit.
fn check_tied_layer<S: Simd>(s: S) {
    let m = crate::nets::model::tests::tied_toy_model();
    let e = m.engine();
    let l = S::LANES;
    for layer in [&e.rin.tail[0], &e.rin.tail[1], &e.rpn.tail[0]] {
        let t = layer.tied.as_ref().expect("tied");
        let (inputs, h, o) = (layer.inputs, t.half_in, layer.outputs);
        // A ReLU's outputs: input pairs 0, 3, 6, ... zero in every lane (both halves).
        let (x, live) = relu_block(inputs, l, 3, |k| (k % h) % 3 == 0);
        let run = |x: &[f32], live: Live| {
            let mut x = x.to_vec();
            let mut y = vec![f32::NAN; o * l];
            tied::tied(s, t, h, o / 2, &mut x, &mut y, true, live);
            y.iter().map(|v| v.to_bits()).collect::<Vec<u32>>()
        };
        let every = run(&x, None);
        assert_eq!(run(&x, Some(live)), every, "{inputs} inputs");
        let first = live.trailing_zeros();
        assert_ne!(
            run(
                &x,
                Some(live & !(1 << first) & !(1 << (first as usize + h)))
            ),
            every
        );
        // Within rounding of the plain layer.
        let mut plain = vec![0.0f32; layer.padded() * l];
        net::dense(s, layer, inputs, o, &x, &mut plain, true, None);
        for (a, b) in every.iter().zip(&plain) {
            assert!(
                (f32::from_bits(*a) - b).abs() < 1e-5,
                "{} vs {b}",
                f32::from_bits(*a)
            );
        }
        // Halves swapped.
        let mut swapped = x.clone();
        let (a, b) = swapped.split_at_mut(h * l);
        a.swap_with_slice(&mut b[..h * l]);
        let out = run(&swapped, None);
        let mh = o / 2 * l;
        assert_eq!(out[..mh], every[mh..]);
        assert_eq!(out[mh..], every[..mh]);
    }
}

#[test]
fn tied_layers_swap_with_their_inputs_and_pass_over_dead_pairs_on_every_path() {
    on_every_path!(check_tied_layer);
}
