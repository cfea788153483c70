//! Multi-class RBF-SVM: one-vs-one over all class pairs (as libsvm), each pair solved by
//! `myograsp::train::smo`; support vectors pooled so prediction evaluates each kernel value once.

use serde::{Deserialize, Serialize};

pub use super::pair::PairMachine;

use super::decision::PairSums;
use crate::error::{Error, Result};
use crate::isa::Isa;
use crate::math::Precision;
use crate::prelude::*;

/// A trained one-vs-one RBF-SVM over `classes` classes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SvmModel {
    /// Kernel width: K(x, x') = exp(−γ‖x − x'‖²).
    pub gamma: f64,
    /// Box constraint the machines were trained with.
    pub c: f64,
    /// Number of classes.
    pub classes: usize,
    /// Input dimension.
    pub dim: usize,
    /// Pooled support vectors, row-major (count × dim).
    pub support_vectors: Vec<f64>,
    /// The class pairs, in the order (0,1), (0,2), …, (k−2,k−1).
    pub machines: Vec<PairMachine>,
}

/// Solver settings for fitting.
#[derive(Clone, Copy, Debug)]
pub struct FitParams {
    /// Box constraint.
    pub c: f64,
    /// Kernel width.
    pub gamma: f64,
    /// SMO tolerance.
    pub eps: f64,
}

/// Squared Euclidean distance.
#[inline]
pub fn sq_dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Every class pair (a, b) with a < b, in libsvm's order: (0,1), (0,2), …, (k−2,k−1).
pub fn class_pairs(classes: usize) -> Vec<(usize, usize)> {
    (0..classes)
        .flat_map(|a| (a + 1..classes).map(move |b| (a, b)))
        .collect()
}

pub use super::rbf::MAX_SUPPORT_VALUE;

impl SvmModel {
    /// Number of pooled support vectors.
    pub fn support_count(&self) -> usize {
        self.support_vectors
            .len()
            .checked_div(self.dim)
            .unwrap_or(0)
    }

    /// γ, C and the class pairs of `machines` (positive class, negative class, in order):
    /// what [`Self::validate`] checks beside the vectors, and an SVM read in place
    /// ([`super::in_place`]) is checked by too.
    pub fn check_machines(
        &self,
        machines: impl ExactSizeIterator<Item = (usize, usize)>,
    ) -> Result<()> {
        let bad = |m: String| Err(Error::data("model SVM", m));
        // A trained γ or C outside these ranges is corruption: γ > 1e6 makes every kernel
        // value of a z-scored input 0, C > 1e12 is no box at all.
        if !(self.gamma > 1e-12 && self.gamma <= 1e6) {
            return bad(format!("gamma {} is outside 1e-12..=1e6", self.gamma));
        }
        if !(self.c > 1e-12 && self.c <= 1e12) {
            return bad(format!("C {} is outside 1e-12..=1e12", self.c));
        }
        let want = self.classes * self.classes.saturating_sub(1) / 2;
        if self.classes < 2 || machines.len() != want {
            return bad(format!(
                "{} machines for {} classes (need {want})",
                machines.len(),
                self.classes
            ));
        }
        // Exactly one machine per class pair, in libsvm's order: a duplicated pair would
        // leave another unjudged and bias the vote.
        for ((pos, neg), (a, b)) in machines.zip(class_pairs(self.classes)) {
            if (pos, neg) != (a, b) {
                return bad(format!(
                    "machine {pos}/{neg} where class pair {a}/{b} belongs (one machine per pair, in order)"
                ));
            }
        }
        Ok(())
    }

    /// Checks shapes and indices (used when loading a model file).
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::data("model SVM", m));
        if self.dim == 0 || !self.support_vectors.len().is_multiple_of(self.dim) {
            return bad(format!(
                "{} support-vector values for dimension {}",
                self.support_vectors.len(),
                self.dim
            ));
        }
        self.check_machines(self.machines.iter().map(|m| (m.pos, m.neg)))?;
        let count = self.support_count() as u32;
        for m in &self.machines {
            if m.pos >= self.classes || m.neg >= self.classes || m.sv.len() != m.coef.len() {
                return bad(format!("machine {}/{} is malformed", m.pos, m.neg));
            }
            if m.sv.iter().any(|&s| s >= count)
                || !m.rho.is_finite()
                || m.coef.iter().any(|c| !c.is_finite())
            {
                return bad(format!(
                    "machine {}/{} refers to missing support vectors or holds non-finite values",
                    m.pos, m.neg
                ));
            }
        }
        // What training can give: every dual coefficient y·α lies in the box |y·α| ≤ C,
        // and ρ is a free support vector's margin, so |ρ| ≤ Σ|y·α| + 1 (an RBF kernel is at
        // most 1). Beyond that a file is corrupt or forged: 1e308 would saturate every
        // decision value and drive the hand with one class whatever the signal.
        let box_c = self.c * (1.0 + 1e-9);
        for m in &self.machines {
            let total: f64 = m.coef.iter().map(|c| c.abs()).sum();
            if m.coef.iter().any(|c| c.abs() > box_c) || m.rho.abs() > total + 1.0 + 1e-6 {
                return bad(format!(
                    "machine {}/{} has coefficients outside the box |y·α| ≤ C = {} or |ρ| beyond their sum",
                    m.pos, m.neg, self.c
                ));
            }
        }
        if self
            .support_vectors
            .iter()
            .any(|v| !v.is_finite() || v.abs() > MAX_SUPPORT_VALUE)
        {
            return bad(format!(
                "a support vector is not finite or beyond ±{MAX_SUPPORT_VALUE:e}"
            ));
        }
        Ok(())
    }

    /// The pairwise decision values Σ yα·K − ρ of every machine, in [`Self::machines`] order,
    /// by the direct `f64` formula. Allocates: this is the reference that the fast path
    /// [`CompiledSvm::predict`] is checked against, and a way to inspect a decision's margins.
    pub fn decision_values(&self, x: &[f64]) -> Vec<f64> {
        let dim = self.dim;
        let sv = |s: u32| {
            self.support_vectors
                .get(s as usize * dim..(s as usize + 1) * dim)
        };
        self.machines
            .iter()
            .map(|m| {
                m.sv.iter()
                    .zip(&m.coef)
                    .filter_map(|(&s, &c)| sv(s).map(|v| c * (-self.gamma * sq_dist(x, v)).exp()))
                    .sum::<f64>()
                    - m.rho
            })
            .collect()
    }

    /// The one-vs-one vote over `decisions` (as from [`Self::decision_values`]): positive
    /// votes for `pos`, otherwise `neg`; ties go to the lowest class index.
    pub fn vote(&self, decisions: &[f64]) -> usize {
        let mut votes = vec![0u32; self.classes];
        for (m, &d) in self.machines.iter().zip(decisions) {
            if let Some(v) = votes.get_mut(if d > 0.0 { m.pos } else { m.neg }) {
                *v += 1;
            }
        }
        most_votes(&votes)
    }

    /// Compiles the model for prediction on this CPU (the widest [`Isa`] it has).
    pub fn compile(&self) -> CompiledSvm {
        self.compile_for(Isa::detect())
    }

    /// Compiles the model with the hot loops for `isa` (the portable variant if the CPU
    /// lacks it): for tests and benchmarks of each variant.
    pub fn compile_for(&self, isa: Isa) -> CompiledSvm {
        self.compile_in(isa, Precision::Double)
    }

    /// [`Self::compile_for`], with the decision sums in `precision`.
    pub fn compile_in(&self, isa: Isa, precision: Precision) -> CompiledSvm {
        let sums = PairSums::new(&self.machines, self.c, self.support_count());
        let blocked = super::rbf::Blocked::new(&self.support_vectors, self.dim);
        let rows = super::rbf::ROWS_AT_ONCE;
        CompiledSvm::assemble(
            isa,
            precision,
            self.gamma,
            blocked,
            sums,
            rows,
            self.classes,
        )
    }
}

/// The machines' decision values from `kernel` into `decisions`, their votes into `votes`,
/// and the class with the most.
fn vote(
    sums: &PairSums,
    isa: Isa,
    precision: Precision,
    kernel: &[f32],
    decisions: &mut [f64],
    votes: &mut [u32],
) -> usize {
    match precision {
        Precision::Double => sums.decisions_with(isa, kernel, decisions),
        Precision::Single => sums.decisions_single(kernel, decisions),
    }
    tally(sums, decisions, votes)
}

/// The machines' votes for `decisions` into `votes`, and the class with the most.
fn tally(sums: &PairSums, decisions: &[f64], votes: &mut [u32]) -> usize {
    votes.iter_mut().for_each(|v| *v = 0);
    for (m, &d) in decisions.iter().enumerate() {
        let (pos, neg) = sums.classes_of(m);
        if let Some(v) = votes.get_mut(if d > 0.0 { pos } else { neg }) {
            *v += 1;
        }
    }
    most_votes(votes)
}

/// The class with the most votes, ties to the lowest index.
fn most_votes(votes: &[u32]) -> usize {
    let mut best = 0;
    for (c, &v) in votes.iter().enumerate() {
        if v > votes[best] {
            best = c;
        }
    }
    best
}

/// An [`SvmModel`] compiled for prediction: its support vectors and decision sums in the
/// layouts the hot loops read ([`super::rbf::Blocked`], [`PairSums`]), the instruction set
/// chosen once, and the buffers every prediction reuses. It carries its model's γ, so it
/// cannot be run with another model's.
#[derive(Clone, Debug)]
pub struct CompiledSvm {
    isa: Isa,
    /// What the decision sums accumulate in (the kernel rows are `f32` either way).
    precision: Precision,
    gamma: f64,
    blocked: super::rbf::Blocked,
    sweep: super::rbf::Sweep,
    /// [`super::rbf::ROWS_AT_ONCE`] kernel rows, each one value per support vector and a
    /// trailing zero (`f32`: the values are computed in `f32`, so storing them wider would
    /// add nothing). A single prediction uses the first.
    kernel: Vec<f32>,
    /// How many rows `kernel` holds.
    rows: usize,
    /// Four of those rows interleaved, for [`PairSums::decisions_of_four`] (empty where
    /// the instruction set has no four-input sums), and the four inputs' decisions.
    kernel4: Vec<f32>,
    decisions4: Vec<f64>,
    sums: PairSums,
    decisions: Vec<f64>,
    votes: Vec<u32>,
}

impl CompiledSvm {
    /// The compiled form of `blocked` and `sums`, with kernel buffers for `rows` inputs at
    /// a time (more rows, fewer passes over the vectors; one on a controller).
    pub(super) fn assemble(
        isa: Isa,
        precision: Precision,
        gamma: f64,
        blocked: super::rbf::Blocked,
        sums: PairSums,
        rows: usize,
        classes: usize,
    ) -> CompiledSvm {
        let four = PairSums::has_four(isa) && sums.has_double();
        CompiledSvm {
            isa,
            precision,
            gamma,
            blocked,
            sweep: super::rbf::Sweep::Forward,
            kernel: vec![0.0f32; rows.max(1) * sums.kernel_len()],
            rows: rows.max(1),
            kernel4: if four {
                vec![0.0f32; 4 * sums.kernel_len()]
            } else {
                Vec::new()
            },
            decisions4: if four {
                vec![0.0; 4 * sums.len()]
            } else {
                Vec::new()
            },
            decisions: vec![0.0; sums.len()],
            sums,
            votes: vec![0; classes],
        }
    }

    /// The support vectors in their compiled layout.
    pub fn blocked(&self) -> &super::rbf::Blocked {
        &self.blocked
    }

    /// The decision sums.
    pub fn sums(&self) -> &PairSums {
        &self.sums
    }

    /// Predicts the class of `x`: the one-vs-one vote, ties to the lowest class index (as
    /// libsvm). Per-class votes and the machines' decision values are kept for
    /// [`Self::votes`] and [`Self::decisions`]. Allocates nothing.
    pub fn predict(&mut self, x: &[f64]) -> usize {
        let count = self.blocked.count();
        super::rbf::kernel_row_with(
            self.isa,
            x,
            &self.blocked,
            self.gamma,
            &mut self.kernel[..count],
            self.sweep,
        );
        self.sweep = self.sweep.reversed();
        self.vote()
    }

    /// Predicts the class of the input whose squared distance to support vector `s` (as
    /// [`super::rbf::distance_row_with`] computes it for [`Self::isa`]) is `distance(s)`:
    /// with distances computed once, each model of a search decides from them alone. The
    /// class and decisions are those of [`Self::predict`] on that input, to the bit.
    /// Allocates nothing.
    pub fn predict_from_distances(&mut self, distance: impl Fn(usize) -> f32) -> usize {
        let count = self.blocked.count();
        for (s, k) in self.kernel[..count].iter_mut().enumerate() {
            *k = distance(s);
        }
        super::rbf::kernel_from_distances(self.isa, &mut self.kernel[..count], self.gamma);
        self.vote()
    }

    /// Predicts each input of `xs` (row-major, [`Self::dim`] values each) as
    /// [`Self::predict`] would, to the bit, calling `each(i, class, decisions)` for input `i`
    /// in order. The inputs go through the kernel [`super::rbf::ROWS_AT_ONCE`] at a time, so
    /// each support vector is read once per group instead of once per input. Allocates
    /// nothing.
    ///
    /// # Panics
    /// If `xs` is not a whole number of inputs.
    pub fn predict_each(&mut self, xs: &[f64], mut each: impl FnMut(usize, usize, &[f64])) {
        let dim = self.dim().max(1);
        assert!(
            xs.len().is_multiple_of(dim),
            "{} values for inputs of {dim}",
            xs.len()
        );
        let (count, len) = (self.blocked.count(), self.sums.kernel_len());
        let mut i = 0;
        for group in xs.chunks(self.rows * dim) {
            super::rbf::kernel_rows_with(
                self.isa,
                group,
                &self.blocked,
                self.gamma,
                &mut self.kernel,
                len,
            );
            let rows = group.len() / dim;
            if self.kernel4.is_empty() {
                for r in 0..rows {
                    let row = &self.kernel[r * len..(r + 1) * len];
                    debug_assert!(row[count] == 0.0);
                    let class = vote(
                        &self.sums,
                        self.isa,
                        self.precision,
                        row,
                        &mut self.decisions,
                        &mut self.votes,
                    );
                    each(i, class, &self.decisions);
                    i += 1;
                }
                continue;
            }
            for first in (0..rows).step_by(4) {
                let four = (rows - first).min(4);
                // Rows past the group's last keep older values: their sums are not read.
                for w in 0..four {
                    let row = &self.kernel[(first + w) * len..(first + w + 1) * len];
                    for (s, &k) in row.iter().enumerate() {
                        self.kernel4[4 * s + w] = k;
                    }
                }
                let done =
                    self.sums
                        .decisions_of_four(self.isa, &self.kernel4, &mut self.decisions4);
                debug_assert!(
                    done,
                    "kernel4 is allocated only where there are four-input sums"
                );
                for w in 0..four {
                    for (m, d) in self.decisions.iter_mut().enumerate() {
                        *d = self.decisions4[4 * m + w];
                    }
                    let class = tally(&self.sums, &self.decisions, &mut self.votes);
                    each(i, class, &self.decisions);
                    i += 1;
                }
            }
        }
    }

    /// The decision values and the vote from the kernel row in `self.kernel`.
    fn vote(&mut self) -> usize {
        let len = self.sums.kernel_len();
        vote(
            &self.sums,
            self.isa,
            self.precision,
            &self.kernel[..len],
            &mut self.decisions,
            &mut self.votes,
        )
    }

    /// Decision values of the machines from the latest prediction, in machine order.
    pub fn decisions(&self) -> &[f64] {
        &self.decisions
    }

    /// Votes per class from the latest prediction.
    pub fn votes(&self) -> &[u32] {
        &self.votes
    }

    /// The instruction set the hot loops run with.
    pub fn isa(&self) -> Isa {
        self.isa
    }

    /// Values per input.
    pub fn dim(&self) -> usize {
        self.blocked.dim()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[allow(unused_imports)]
    use crate::prelude::*;
    use crate::rng::Rng;

    #[test]
    fn prediction_is_right_for_a_model_whose_vectors_serve_odd_pairs() {
        // Not what training makes (a vector's class fixes its sign in every pair), but a
        // model file may say it: the fast path must still compute the same sums.
        let mut rng = Rng::new(3);
        let dim = 4;
        let model = SvmModel {
            gamma: 0.5,
            c: 1.0,
            classes: 3,
            dim,
            support_vectors: (0..6 * dim).map(|_| rng.normal()).collect(), // vector 5 is unused
            machines: vec![
                PairMachine {
                    pos: 0,
                    neg: 1,
                    sv: vec![0, 1, 4],
                    coef: vec![0.7, -0.2, 0.4],
                    rho: 0.1,
                },
                PairMachine {
                    pos: 0,
                    neg: 2,
                    sv: vec![1, 2, 2],
                    coef: vec![0.5, -0.3, -0.1],
                    rho: -0.2,
                },
                PairMachine {
                    pos: 1,
                    neg: 2,
                    sv: vec![3, 0],
                    coef: vec![0.9, -0.6],
                    rho: 0.0,
                },
            ],
        };
        model.validate().unwrap();
        for _ in 0..300 {
            let q: Vec<f64> = (0..dim).map(|_| rng.normal()).collect();
            let d = model.decision_values(&q);
            if d.iter().all(|v| v.abs() > 1e-6) {
                for isa in Isa::available() {
                    assert_eq!(model.compile_for(isa).predict(&q), model.vote(&d));
                }
            }
        }
    }
}
