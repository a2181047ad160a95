//! The blocked full-batch iteration (issue 17): forward pass, loss,
//! backpropagation and the weight gradients in one sweep over blocks of
//! examples, with every buffer allocated once.
//!
//! # Layout
//!
//! Examples are grouped in blocks of [`LANES`] (the batch is padded with
//! zero examples to a whole number of blocks; their output deltas are
//! masked to zero, so they add nothing to the gradient or the loss). A layer
//! of width `w` stores block `b` as `w` rows of `[f64; LANES]`, one row per
//! neuron, at `buf[b * w..(b + 1) * w]`: the rows one block's product reads
//! are contiguous, and each product is a sum of `LANES`-wide multiply-adds
//! that the compiler turns into vector instructions.
//!
//! # Kernels
//!
//! - `Z = W A + b` for a tile of 4 neurons x one block: 8 vector
//!   accumulators in registers, the inputs streamed once per tile
//!   ([`tile`]); the sigmoid (forward) or the factor `a (1 - a)` (backward)
//!   applied before the tile is stored.
//! - `dW += delta A^T` over a *superblock* of blocks (held in L1) for a
//!   2 x 2 tile of weights, `LANES`-wide partial sums kept per weight and
//!   reduced in a fixed order at the end of the iteration.
//!
//! # Instruction set
//!
//! The kernels are plain safe Rust. [`dispatch`] runs them inside
//! `pulp::x86::V3::vectorize` (AVX2 + FMA, detected at run time) where the
//! CPU has it, with fused multiply-adds; elsewhere they run with the
//! target's baseline instructions and separate multiply and add (a software
//! `fma` would be slow). A machine always takes the same path, so training
//! is deterministic for a seed; two machines with different instruction
//! sets may differ in the last bits (as faer's own kernels do).

use crate::fastmath::sigmoid_fused;
use crate::loss::Loss;
use crate::model::Batch;

/// Examples per block: one AVX-512 register, two AVX2 registers.
pub(crate) const LANES: usize = 8;

/// Outputs per forward/backward tile.
const TILE: usize = 4;

/// One block row: a value for each of [`LANES`] examples.
type Row = [f64; LANES];

/// Code that is compiled twice, with (`F = true`) and without fused
/// multiply-adds, and run by [`dispatch`].
pub(crate) trait Kernel {
    /// What the kernel returns.
    type Output;
    /// Runs the kernel; `F` selects `mul_add` over `a * b + c`.
    fn run<const F: bool>(self) -> Self::Output;
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
struct Fused<K>(K);

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
impl<K: Kernel> pulp::NullaryFnOnce for Fused<K> {
    type Output = K::Output;
    #[inline(always)]
    fn call(self) -> K::Output {
        self.0.run::<true>()
    }
}

/// Runs `k` with the best instruction set this CPU offers (see the module
/// docs).
#[inline]
pub(crate) fn dispatch<K: Kernel>(k: K) -> K::Output {
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    {
        if let Some(simd) = pulp::x86::V3::try_new() {
            return simd.vectorize(Fused(k));
        }
        k.run::<false>()
    }
    #[cfg(target_arch = "aarch64")]
    {
        // NEON has a fused multiply-add in the baseline.
        k.run::<true>()
    }
    #[cfg(not(any(target_arch = "x86", target_arch = "x86_64", target_arch = "aarch64")))]
    {
        k.run::<false>()
    }
}

#[inline(always)]
fn fma<const F: bool>(a: f64, b: f64, c: f64) -> f64 {
    if F { a.mul_add(b, c) } else { a * b + c }
}

/// `init[t] + sum_i w[i][t] * x[i]` for `T` neurons of one block.
#[inline(always)]
fn tile<const F: bool, const T: usize>(w: &[[f64; T]], init: &[f64; T], x: &[Row]) -> [Row; T] {
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    if F {
        // Only reached inside `dispatch`'s AVX2 + FMA context.
        if let Some(simd) = pulp::x86::V3::try_new() {
            return tile_v3::<T>(simd, w, init, x);
        }
    }
    let mut acc = [[0.0; LANES]; T];
    for (a, &b) in acc.iter_mut().zip(init) {
        *a = [b; LANES];
    }
    for (wi, xi) in w.iter().zip(x) {
        for (a, &wt) in acc.iter_mut().zip(wi) {
            for (al, &xl) in a.iter_mut().zip(xi) {
                *al = fma::<F>(wt, xl, *al);
            }
        }
    }
    acc
}

/// [`tile`] in explicit AVX2 vectors (a row is two `f64x4`): the compiler's
/// own vectorisation of the generic loop left some of the `4 x 8`
/// accumulators scalar and spilled them.
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[inline(always)]
fn tile_v3<const T: usize>(
    simd: pulp::x86::V3,
    w: &[[f64; T]],
    init: &[f64; T],
    x: &[Row],
) -> [Row; T] {
    use pulp::Simd;
    use pulp::f64x4;
    let zero = simd.splat_f64s(0.0);
    let mut acc: [[f64x4; 2]; T] = [[zero; 2]; T];
    for (a, &b) in acc.iter_mut().zip(init) {
        *a = [simd.splat_f64s(b); 2];
    }
    for (wi, xi) in w.iter().zip(x) {
        let xv: [f64x4; 2] = pulp::cast(*xi);
        for (a, &wt) in acc.iter_mut().zip(wi) {
            let wv = simd.splat_f64s(wt);
            a[0] = simd.mul_add_f64s(wv, xv[0], a[0]);
            a[1] = simd.mul_add_f64s(wv, xv[1], a[1]);
        }
    }
    acc.map(pulp::cast)
}

/// What a tile does to its sums before storing them.
#[derive(Clone, Copy)]
enum Epilogue<'a> {
    /// Linear output layer.
    Identity,
    /// Sigmoid hidden layer.
    Sigmoid,
    /// Backward: times `a (1 - a)` of the given rows (the activations of
    /// the layer the delta belongs to).
    SigmoidDerivative(&'a [Row]),
}

/// `out[b][j] = epilogue(init[j] + sum_i w[j][i] x[b][i])` for the blocks
/// of `x`. `packed` holds `w` in tiles (see [`pack_forward`]), `init` one
/// value per output.
#[inline(always)]
fn product<const F: bool>(
    packed: &[f64],
    init: &[f64],
    x: &[Row],
    out: &mut [Row],
    inputs: usize,
    outputs: usize,
    epilogue: Epilogue<'_>,
) {
    for (blk, (xb, ob)) in x
        .chunks_exact(inputs)
        .zip(out.chunks_exact_mut(outputs))
        .enumerate()
    {
        let mut j = 0;
        while j < outputs {
            let t = (outputs - j).min(TILE);
            let w = &packed[j * inputs..(j + t) * inputs];
            let dst = &mut ob[j..j + t];
            match t {
                4 => store::<F, 4>(w, &init[j..j + 4], xb, dst),
                3 => store::<F, 3>(w, &init[j..j + 3], xb, dst),
                2 => store::<F, 2>(w, &init[j..j + 2], xb, dst),
                _ => store::<F, 1>(w, &init[j..j + 1], xb, dst),
            }
            j += t;
        }
        // The epilogue as a flat loop over the block (which the compiler
        // vectorises; per tile, the sigmoid's bit operations stay scalar).
        let flat = ob.as_flattened_mut();
        match epilogue {
            Epilogue::Identity => {}
            Epilogue::Sigmoid => {
                for v in flat.iter_mut() {
                    *v = sigmoid_fused::<F>(*v);
                }
            }
            Epilogue::SigmoidDerivative(a) => {
                let a = a[blk * outputs..(blk + 1) * outputs].as_flattened();
                for (v, &s) in flat.iter_mut().zip(a) {
                    *v *= s * (1.0 - s);
                }
            }
        }
    }
}

#[inline(always)]
fn store<const F: bool, const T: usize>(w: &[f64], init: &[f64], x: &[Row], dst: &mut [Row]) {
    let (w, _) = w.as_chunks::<T>();
    let mut b = [0.0; T];
    b.copy_from_slice(init);
    let acc = tile::<F, T>(w, &b, x);
    dst.copy_from_slice(&acc);
}

/// Packs the column-major `outputs x inputs` matrix `w` for [`product`]:
/// tiles of up to [`TILE`] outputs, each `inputs` rows of its outputs.
fn pack_forward(w: &[f64], inputs: usize, outputs: usize, packed: &mut [f64]) {
    let mut j = 0;
    while j < outputs {
        let t = (outputs - j).min(TILE);
        let dst = &mut packed[j * inputs..(j + t) * inputs];
        for (i, row) in dst.chunks_exact_mut(t).enumerate() {
            row.copy_from_slice(&w[i * outputs + j..i * outputs + j + t]);
        }
        j += t;
    }
}

/// Packs `w^T` (an `inputs x outputs` product: deltas back through `w`).
fn pack_backward(w: &[f64], inputs: usize, outputs: usize, packed: &mut [f64]) {
    let mut i = 0;
    while i < inputs {
        let t = (inputs - i).min(TILE);
        let dst = &mut packed[i * outputs..(i + t) * outputs];
        for (j, row) in dst.chunks_exact_mut(t).enumerate() {
            for (q, v) in row.iter_mut().enumerate() {
                *v = w[(i + q) * outputs + j];
            }
        }
        i += t;
    }
}

/// `acc[i * outputs + j] += sum_b delta[b][j] * a[b][i]` lane by lane, over
/// the blocks of `delta` and `a` (one superblock).
#[inline(always)]
fn accumulate<const F: bool>(
    delta: &[Row],
    a: &[Row],
    acc: &mut [Row],
    bias: &mut [Row],
    inputs: usize,
    outputs: usize,
) {
    let mut i = 0;
    while i < inputs {
        let ti = (inputs - i).min(2);
        let mut j = 0;
        while j < outputs {
            let tj = (outputs - j).min(2);
            match (tj, ti) {
                (2, 2) => acc_tile::<F, 2, 2>(delta, a, acc, inputs, outputs, j, i),
                (2, _) => acc_tile::<F, 2, 1>(delta, a, acc, inputs, outputs, j, i),
                (_, 2) => acc_tile::<F, 1, 2>(delta, a, acc, inputs, outputs, j, i),
                _ => acc_tile::<F, 1, 1>(delta, a, acc, inputs, outputs, j, i),
            }
            j += tj;
        }
        i += ti;
    }
    let bias = bias.as_flattened_mut();
    for db in delta.chunks_exact(outputs) {
        for (b, &d) in bias.iter_mut().zip(db.as_flattened()) {
            *b += d;
        }
    }
}

#[inline(always)]
fn acc_tile<const F: bool, const TJ: usize, const TI: usize>(
    delta: &[Row],
    a: &[Row],
    acc: &mut [Row],
    inputs: usize,
    outputs: usize,
    j: usize,
    i: usize,
) {
    let mut s = [[[0.0; LANES]; TI]; TJ];
    for (tj, sj) in s.iter_mut().enumerate() {
        for (ti, sji) in sj.iter_mut().enumerate() {
            *sji = acc[(i + ti) * outputs + j + tj];
        }
    }
    for (db, ab) in delta.chunks_exact(outputs).zip(a.chunks_exact(inputs)) {
        let d = &db[j..j + TJ];
        let x = &ab[i..i + TI];
        for (sj, dj) in s.iter_mut().zip(d) {
            for (sji, xi) in sj.iter_mut().zip(x) {
                for ((sl, &dl), &xl) in sji.iter_mut().zip(dj).zip(xi) {
                    *sl = fma::<F>(dl, xl, *sl);
                }
            }
        }
    }
    for (tj, sj) in s.iter().enumerate() {
        for (ti, sji) in sj.iter().enumerate() {
            acc[(i + ti) * outputs + j + tj] = *sji;
        }
    }
}

/// Sum of the lanes of a row, in a fixed order (a pairwise tree).
#[inline(always)]
fn lane_sum(r: &Row) -> f64 {
    ((r[0] + r[4]) + (r[2] + r[6])) + ((r[1] + r[5]) + (r[3] + r[7]))
}

/// Shape of one weight layer and where it sits in the flat parameters.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LayerShape {
    pub(crate) inputs: usize,
    pub(crate) outputs: usize,
    pub(crate) weights: usize,
    pub(crate) bias: usize,
}

/// A training set in the blocked layout with every buffer of an iteration.
#[derive(Clone, Debug)]
pub(crate) struct Blocked {
    /// Real examples.
    n: usize,
    /// Blocks (`ceil(n / LANES)`).
    blocks: usize,
    /// Blocks per superblock of the weight-gradient sweep.
    superblock: usize,
    k: usize,
    layers: Vec<LayerShape>,
    /// Inputs, `blocks * inputs` rows.
    x: Vec<Row>,
    /// Squared-error targets, `blocks * K` rows (0 in the padding).
    targets: Vec<Row>,
    /// 1 for a real example, 0 for padding, `blocks` rows.
    mask: Vec<Row>,
    /// `order[i * K + p]`: the strategy at place `p` of example `i`.
    order: Vec<usize>,
    /// Per layer, `blocks * outputs_l` rows (after the sigmoid if hidden).
    acts: Vec<Vec<Row>>,
    /// Per layer, `dL/dZ_l`, `blocks * outputs_l` rows.
    deltas: Vec<Vec<Row>>,
    /// Per layer, lane-wise partial sums of the weight gradient
    /// (column-major like the parameters) and of the bias gradient.
    gw: Vec<Vec<Row>>,
    gb: Vec<Vec<Row>>,
    /// Per layer, the weights packed for the forward and backward products.
    fwd: Vec<Vec<f64>>,
    bwd: Vec<Vec<f64>>,
    /// Scratch of K values each (Plackett-Luce).
    s: Vec<f64>,
    e: Vec<f64>,
    /// Zeros, as wide as the widest layer (the backward products' start).
    zeros: Vec<f64>,
}

impl Blocked {
    /// The blocked copy of `batch` for a network with `layers`.
    pub(crate) fn new(batch: &Batch, layers: Vec<LayerShape>) -> Self {
        let (n, k) = (batch.n, batch.k);
        let blocks = n.div_ceil(LANES);
        let d = batch.x.ncols();
        let mut x = vec![[0.0; LANES]; blocks * d];
        for j in 0..d {
            for (i, &v) in batch.x.col_as_slice(j).iter().enumerate() {
                x[(i / LANES) * d + j][i % LANES] = v;
            }
        }
        let mut targets = vec![[0.0; LANES]; blocks * k];
        for j in 0..k {
            for (i, &v) in batch.targets.col_as_slice(j).iter().enumerate() {
                targets[(i / LANES) * k + j][i % LANES] = v;
            }
        }
        let mut mask = vec![[0.0; LANES]; blocks];
        for i in 0..n {
            mask[i / LANES][i % LANES] = 1.0;
        }
        let rows = |w: usize| vec![[0.0; LANES]; blocks * w];
        let widest = layers
            .iter()
            .map(|l| l.inputs.max(l.outputs))
            .max()
            .unwrap_or(1);
        // Superblock: the rows of the widest layer pair stay within ~24 KiB.
        let superblock = (24 * 1024 / (2 * widest * LANES * 8)).clamp(2, 32);
        Self {
            n,
            blocks,
            superblock,
            k,
            acts: layers.iter().map(|l| rows(l.outputs)).collect(),
            deltas: layers.iter().map(|l| rows(l.outputs)).collect(),
            gw: layers
                .iter()
                .map(|l| vec![[0.0; LANES]; l.inputs * l.outputs])
                .collect(),
            gb: layers
                .iter()
                .map(|l| vec![[0.0; LANES]; l.outputs])
                .collect(),
            fwd: layers
                .iter()
                .map(|l| vec![0.0; l.inputs * l.outputs])
                .collect(),
            bwd: layers
                .iter()
                .map(|l| vec![0.0; l.inputs * l.outputs])
                .collect(),
            layers,
            x,
            targets,
            mask,
            order: batch.order.clone(),
            s: vec![0.0; k],
            e: vec![0.0; k],
            zeros: vec![0.0; widest],
        }
    }

    /// Loss at `params`; with `grad`, also `dL/dtheta` into it (the
    /// parameters' layout).
    pub(crate) fn loss_and_gradient(
        &mut self,
        params: &[f64],
        loss: Loss,
        grad: Option<&mut [f64]>,
    ) -> f64 {
        dispatch(Iteration {
            b: self,
            params,
            loss,
            grad,
        })
    }
}

struct Iteration<'a> {
    b: &'a mut Blocked,
    params: &'a [f64],
    loss: Loss,
    grad: Option<&'a mut [f64]>,
}

impl Kernel for Iteration<'_> {
    type Output = f64;

    #[inline(always)]
    fn run<const F: bool>(self) -> f64 {
        let Iteration {
            b,
            params,
            loss,
            grad,
        } = self;
        let last = b.layers.len() - 1;
        for (l, ly) in b.layers.iter().enumerate() {
            let w = &params[ly.weights..ly.bias];
            pack_forward(w, ly.inputs, ly.outputs, &mut b.fwd[l]);
            if grad.is_some() && l > 0 {
                pack_backward(w, ly.inputs, ly.outputs, &mut b.bwd[l]);
            }
        }
        let sb = b.superblock;
        let mut total = 0.0;
        let mut lanes = [0.0; LANES];
        for g in b.gw.iter_mut().chain(b.gb.iter_mut()) {
            g.fill([0.0; LANES]);
        }
        let mut start = 0;
        while start < b.blocks {
            let end = (start + sb).min(b.blocks);
            // forward
            for (l, ly) in b.layers.iter().enumerate() {
                let (prev, rest) = b.acts.split_at_mut(l);
                let input = if l == 0 {
                    &b.x[start * ly.inputs..end * ly.inputs]
                } else {
                    &prev[l - 1][start * ly.inputs..end * ly.inputs]
                };
                let out = &mut rest[0][start * ly.outputs..end * ly.outputs];
                let ep = if l < last {
                    Epilogue::Sigmoid
                } else {
                    Epilogue::Identity
                };
                product::<F>(
                    &b.fwd[l],
                    &params[ly.bias..ly.bias + ly.outputs],
                    input,
                    out,
                    ly.inputs,
                    ly.outputs,
                    ep,
                );
            }
            // loss and dL/dY
            let k = b.k;
            let y = &b.acts[last][start * k..end * k];
            let g = &mut b.deltas[last][start * k..end * k];
            match loss {
                Loss::SquaredError => {
                    let inv_n = 1.0 / b.n as f64;
                    let t = &b.targets[start * k..end * k];
                    let m = &b.mask[start..end];
                    for (((yb, tb), gb), mb) in y
                        .chunks_exact(k)
                        .zip(t.chunks_exact(k))
                        .zip(g.chunks_exact_mut(k))
                        .zip(m)
                    {
                        for ((yr, tr), gr) in yb.iter().zip(tb).zip(gb.iter_mut()) {
                            for l in 0..LANES {
                                let e = (yr[l] - tr[l]) * mb[l];
                                lanes[l] += 0.5 * e * e;
                                gr[l] = e * inv_n;
                            }
                        }
                    }
                }
                Loss::PlackettLuce => {
                    let first = start * LANES;
                    let stop = (end * LANES).min(b.n);
                    total += plackett_luce(
                        y,
                        g,
                        &b.order[first * k..stop * k],
                        k,
                        b.n,
                        &mut b.s,
                        &mut b.e,
                    );
                }
                Loss::Pairwise => {
                    let first = start * LANES;
                    let stop = (end * LANES).min(b.n);
                    total += pairwise(
                        y,
                        g,
                        &b.order[first * k..stop * k],
                        k,
                        b.n,
                        &mut b.s,
                        &mut b.e,
                    );
                }
            }
            if grad.is_none() {
                start = end;
                continue;
            }
            // backward
            for l in (0..=last).rev() {
                let ly = b.layers[l];
                let (dprev, drest) = b.deltas.split_at_mut(l);
                let delta = &drest[0][start * ly.outputs..end * ly.outputs];
                let a = if l == 0 {
                    &b.x[start * ly.inputs..end * ly.inputs]
                } else {
                    &b.acts[l - 1][start * ly.inputs..end * ly.inputs]
                };
                accumulate::<F>(delta, a, &mut b.gw[l], &mut b.gb[l], ly.inputs, ly.outputs);
                if l > 0 {
                    product::<F>(
                        &b.bwd[l],
                        &b.zeros[..ly.inputs],
                        delta,
                        &mut dprev[l - 1][start * ly.inputs..end * ly.inputs],
                        ly.outputs,
                        ly.inputs,
                        Epilogue::SigmoidDerivative(a),
                    );
                }
            }
            start = end;
        }
        if let Some(grad) = grad {
            for (l, ly) in b.layers.iter().enumerate() {
                for (g, r) in grad[ly.weights..ly.bias].iter_mut().zip(&b.gw[l]) {
                    *g = lane_sum(r);
                }
                for (g, r) in grad[ly.bias..ly.bias + ly.outputs].iter_mut().zip(&b.gb[l]) {
                    *g = lane_sum(r);
                }
            }
        }
        match loss {
            Loss::SquaredError => lane_sum(&lanes) / b.n as f64,
            Loss::PlackettLuce | Loss::Pairwise => total / b.n as f64,
        }
    }
}

/// Plackett-Luce loss (unscaled sum) of the examples `order` covers, the
/// first of them at lane 0 of `y`'s first block; `dL/dY` into `g` (scaled by
/// `1 / n`). The same arithmetic as `loss::plackett_luce`.
#[inline(always)]
fn plackett_luce(
    y: &[Row],
    g: &mut [Row],
    order: &[usize],
    k: usize,
    n: usize,
    s: &mut [f64],
    e: &mut [f64],
) -> f64 {
    let inv_n = 1.0 / n as f64;
    let mut loss = 0.0;
    for (i, ord) in order.chunks_exact(k).enumerate() {
        let (blk, lane) = (i / LANES, i % LANES);
        let yb = &y[blk * k..(blk + 1) * k];
        let mut m = f64::NEG_INFINITY;
        for (sp, &strategy) in s.iter_mut().zip(ord) {
            *sp = -yb[strategy][lane];
            m = m.max(*sp);
        }
        for (ep, &sp) in e.iter_mut().zip(s.iter()) {
            *ep = crate::fastmath::exp(sp - m);
        }
        let mut suffix = 0.0;
        for p in (0..k).rev() {
            suffix += e[p];
            loss += m + crate::fastmath::ln(suffix) - s[p];
            s[p] = suffix;
        }
        let gb = &mut g[blk * k..(blk + 1) * k];
        let mut c = 0.0;
        for q in 0..k {
            c += 1.0 / s[q];
            gb[ord[q]][lane] = -(e[q] * c - 1.0) * inv_n;
        }
    }
    loss
}

/// The pairwise logistic loss (unscaled sum) of the examples `order`
/// covers, laid out as in [`plackett_luce`]; `dL/dY` into `g` (scaled by
/// `1 / n`). The per-example arithmetic is `loss::pairwise_one`'s.
#[inline(always)]
fn pairwise(
    y: &[Row],
    g: &mut [Row],
    order: &[usize],
    k: usize,
    n: usize,
    s: &mut [f64],
    gs: &mut [f64],
) -> f64 {
    let inv_n = 1.0 / n as f64;
    let mut loss = 0.0;
    for (i, ord) in order.chunks_exact(k).enumerate() {
        let (blk, lane) = (i / LANES, i % LANES);
        let yb = &y[blk * k..(blk + 1) * k];
        for (sp, &strategy) in s.iter_mut().zip(ord) {
            *sp = -yb[strategy][lane];
        }
        loss += crate::loss::pairwise_one(s, gs);
        let gb = &mut g[blk * k..(blk + 1) * k];
        for (gp, &strategy) in gs.iter().zip(ord) {
            gb[strategy][lane] = -gp * inv_n;
        }
    }
    loss
}
