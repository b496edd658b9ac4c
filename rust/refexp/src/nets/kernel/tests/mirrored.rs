//! The kernels' tests of the layers computed from the mirror's tying in their own ways: RPN's
//! tied output layer and RIN's first two layers pair by pair.

use super::super::*;
use super::relu_block;

/// RPN's mirror-tied output layer on a block: within rounding of the plain layer, and with
/// its inputs' halves swapped, right of and left of swapped and the others the same, bit for
/// bit.
fn check_mirror_out<S: Simd>(s: S) {
    let m = crate::nets::model::tests::tied_toy_model();
    let e = m.engine();
    let l = S::LANES;
    let layer = &e.rpn.tail[1];
    let t = layer.mirror.as_ref().expect("mirror-tied");
    let (inputs, h) = (layer.inputs, t.half_in);
    let (x, _) = relu_block(inputs, l, 5, |k| k % 4 == 1);
    let run = |x: &[f32]| {
        let mut y = vec![f32::NAN; layer.padded() * l];
        mirror_out::mirror_out(s, t, h, x, &mut y);
        y[..COUNT * l]
            .iter()
            .map(|v| v.to_bits())
            .collect::<Vec<u32>>()
    };
    let every = run(&x);
    let mut plain = vec![0.0f32; layer.padded() * l];
    net::dense(s, layer, inputs, COUNT, &x, &mut plain, false, None);
    for (a, b) in every.iter().zip(&plain) {
        let a = f32::from_bits(*a);
        assert!((a - b).abs() < 1e-5, "{a} vs {b}");
    }
    let mut swapped = x.clone();
    let (a, b) = swapped.split_at_mut(h * l);
    a.swap_with_slice(&mut b[..h * l]);
    let out = run(&swapped);
    assert_eq!(out[..l], every[l..2 * l]);
    assert_eq!(out[l..2 * l], every[..l]);
    assert_eq!(out[2 * l..], every[2 * l..]);
}

#[test]
fn the_mirror_tied_output_layer_swaps_right_and_left_with_its_inputs_on_every_path() {
    on_every_path!(check_mirror_out);
}

/// RIN's first two layers pair by pair give the bits of the first layer's sums written
/// transposed and the tied layer after, for full and partial blocks, with most input pairs
/// zero in every pair (passed over) and with few.
fn check_by_pair<S: Simd>(s: S) {
    let l = S::LANES;
    if l != 8 {
        return;
    }
    let m = crate::nets::model::tests::tied_toy_model();
    let e = m.engine();
    let (net, wd) = (&e.rin, e.rin.width);
    let t = net.tail[0].tied.as_ref().expect("tied");
    let h = t.half_in;
    let (rows, _) = relu_block(wd, 9, 7, |_| false);
    let rows: Vec<f32> = rows.iter().map(|v| v - 0.3).collect();
    for dead_units in [false, true] {
        // Target rows 0..3, reference rows 3..9; with `dead_units`, units of both halves
        // below zero in every target row.
        let mut tr = rows.clone();
        if dead_units {
            for row in tr.chunks_exact_mut(wd).take(3) {
                for (u, v) in row.iter_mut().enumerate() {
                    if u % h >= 6 {
                        *v = -5.0;
                    }
                }
            }
        }
        for used in [8, 3] {
            let t_idx: [usize; MAX_LANES] = std::array::from_fn(|k| k % 3);
            let r_idx: [usize; MAX_LANES] = std::array::from_fn(|k| 3 + k % 6);
            let mut scratch = vec![f32::NAN; net.scratch_len()];
            by_pair::first_two(s, net, h, &mut scratch, &t_idx, &tr, &r_idx, &tr, used);
            let mut x = vec![0.0f32; wd * l];
            for lane in 0..l {
                for u in 0..wd {
                    let v = tr[t_idx[lane] * wd + u] + tr[r_idx[lane] * wd + u];
                    x[u * l + lane] = if v > 0.0 { v } else { 0.0 };
                }
            }
            let mut y = vec![f32::NAN; 2 * t.half_out * l];
            tied::tied(s, t, h, t.half_out, &mut x, &mut y, true, None);
            for o in 0..2 * t.half_out {
                for lane in 0..used {
                    let (a, b) = (scratch[o * l + lane], y[o * l + lane]);
                    assert_eq!(a.to_bits(), b.to_bits(), "{dead_units} {used} {o} {lane}");
                }
            }
        }
    }
}

#[test]
fn rins_first_two_layers_pair_by_pair_give_the_tied_layers_bits_on_every_path() {
    on_every_path!(check_by_pair);
}

/// The paper's tied networks run straight ([`net::Shape`]) give the bits of the loop over
/// their layers, from the first tail layer (with the first layer's live units, and without)
/// and, for RIN, from the second (as after RIN's first two layers pair by pair).
fn check_shapes<S: Simd>(s: S) {
    let l = S::LANES;
    let m = crate::nets::model::tests::tied_toy_model();
    let e = m.engine();
    for (net, shape) in [(&e.rpn, net::Shape::Rpn), (&e.rin, net::Shape::Rin)] {
        assert_eq!(net.shape, shape);
        let mut other = net.clone();
        other.shape = net::Shape::Other;
        let starts: &[usize] = if shape == net::Shape::Rin {
            &[0, 1]
        } else {
            &[0]
        };
        for &start in starts {
            for seed in 0..4 {
                let inputs = net.tail[start].inputs;
                let (x, live) = relu_block(inputs, l, 40 + seed, |k| k % 3 == 2);
                let live = (start == 0 && seed % 2 == 0).then_some(live);
                let run = |n: &net::Net| {
                    let mut scratch = vec![0.0f32; n.scratch_len()];
                    scratch[..x.len()].copy_from_slice(&x);
                    let out = n.tail_layers(s, &mut scratch, live, start);
                    out.iter().map(|v| v.to_bits()).collect::<Vec<u32>>()
                };
                assert_eq!(
                    run(net),
                    run(&other),
                    "{shape:?} from layer {start}, seed {seed}"
                );
            }
        }
    }
    // Another shape runs through the loop.
    let plain = crate::nets::model::tests::toy_model();
    assert_eq!(plain.engine().rpn.shape, net::Shape::Other);
}

#[test]
fn the_papers_tied_networks_run_straight_give_the_loops_bits_on_every_path() {
    on_every_path!(check_shapes);
}
