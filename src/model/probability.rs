//! Calibrated class probabilities from one-vs-one decision values, as libsvm computes them:
//! a Platt sigmoid per class pair, fitted on out-of-fold decision values (Lin, Lin & Weng's
//! Newton method), then the pairwise probabilities coupled into one distribution (Wu, Lin &
//! Weng's method 2). The probability of the decided class is the decision's confidence.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Pairwise probabilities are kept within [MIN_PROB, 1 − MIN_PROB] (libsvm's bound).
const MIN_PROB: f64 = 1e-7;

/// One Platt sigmoid per class pair: P(pos | pos or neg, f) = 1 / (1 + exp(A·f + B)).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairSigmoids {
    /// A of each machine, in machine order.
    pub a: Vec<f64>,
    /// B of each machine, in machine order.
    pub b: Vec<f64>,
}

impl PairSigmoids {
    /// Checks there is one finite (A, B) per machine.
    pub fn validate(&self, machines: usize) -> Result<()> {
        if self.a.len() != machines || self.b.len() != machines {
            return Err(Error::data(
                "model probability",
                format!(
                    "{} and {} sigmoid parameters for {machines} class pairs",
                    self.a.len(),
                    self.b.len()
                ),
            ));
        }
        if self
            .a
            .iter()
            .chain(&self.b)
            .any(|v| !v.is_finite() || v.abs() > 1e6)
        {
            return Err(Error::data(
                "model probability",
                "a sigmoid parameter is not finite or beyond ±1e6",
            ));
        }
        Ok(())
    }

    /// P(pos) of machine `m` at decision value `f`, clamped as libsvm does.
    pub fn pair_probability(&self, m: usize, f: f64) -> f64 {
        sigmoid(f, self.a[m], self.b[m]).clamp(MIN_PROB, 1.0 - MIN_PROB)
    }
}

fn sigmoid(f: f64, a: f64, b: f64) -> f64 {
    let t = f * a + b;
    if t >= 0.0 {
        (-t).exp() / (1.0 + (-t).exp())
    } else {
        1.0 / (1.0 + t.exp())
    }
}

/// Fits one Platt sigmoid to decision values `dec` with labels `pos` (true = the positive
/// class), as libsvm's `sigmoid_train`. Returns (A, B).
pub fn fit_sigmoid(dec: &[f64], pos: &[bool]) -> (f64, f64) {
    let prior1 = pos.iter().filter(|&&p| p).count() as f64;
    let prior0 = pos.len() as f64 - prior1;
    let (max_iter, min_step, sigma, eps) = (100, 1e-10, 1e-12, 1e-5);
    let hi = (prior1 + 1.0) / (prior1 + 2.0);
    let lo = 1.0 / (prior0 + 2.0);
    let t: Vec<f64> = pos.iter().map(|&p| if p { hi } else { lo }).collect();
    let objective = |a: f64, b: f64| -> f64 {
        dec.iter()
            .zip(&t)
            .map(|(&f, &ti)| {
                let x = f * a + b;
                if x >= 0.0 {
                    ti * x + (-x).exp().ln_1p()
                } else {
                    (ti - 1.0) * x + x.exp().ln_1p()
                }
            })
            .sum()
    };
    let (mut a, mut b) = (0.0, ((prior0 + 1.0) / (prior1 + 1.0)).ln());
    let mut fval = objective(a, b);
    for _ in 0..max_iter {
        let (mut h11, mut h22, mut h21, mut g1, mut g2) = (sigma, sigma, 0.0, 0.0, 0.0);
        for (&f, &ti) in dec.iter().zip(&t) {
            let x = f * a + b;
            let (p, q) = if x >= 0.0 {
                ((-x).exp() / (1.0 + (-x).exp()), 1.0 / (1.0 + (-x).exp()))
            } else {
                (1.0 / (1.0 + x.exp()), x.exp() / (1.0 + x.exp()))
            };
            let d2 = p * q;
            h11 += f * f * d2;
            h22 += d2;
            h21 += f * d2;
            let d1 = ti - p;
            g1 += f * d1;
            g2 += d1;
        }
        if g1.abs() < eps && g2.abs() < eps {
            break;
        }
        let det = h11 * h22 - h21 * h21;
        let da = -(h22 * g1 - h21 * g2) / det;
        let db = -(-h21 * g1 + h11 * g2) / det;
        let gd = g1 * da + g2 * db;
        let mut step = 1.0;
        while step >= min_step {
            let (na, nb) = (a + step * da, b + step * db);
            let nf = objective(na, nb);
            if nf < fval + 1e-4 * step * gd {
                (a, b, fval) = (na, nb, nf);
                break;
            }
            step /= 2.0;
        }
        if step < min_step {
            break;
        }
    }
    (a, b)
}

/// Couples pairwise probabilities into class probabilities (libsvm's
/// `multiclass_probability`), with every buffer owned: [`Coupling::couple`] allocates nothing.
#[derive(Clone, Debug)]
pub struct Coupling {
    k: usize,
    r: Vec<f64>,
    q: Vec<f64>,
    qp: Vec<f64>,
    /// The class probabilities of the latest [`Coupling::couple`].
    pub p: Vec<f64>,
}

impl Coupling {
    /// Buffers for `k` classes.
    pub fn new(k: usize) -> Self {
        Coupling {
            k,
            r: vec![0.0; k * k],
            q: vec![0.0; k * k],
            qp: vec![0.0; k],
            p: vec![0.0; k],
        }
    }

    /// Class probabilities from the decision values `dec` of the machines `pairs` (pos, neg)
    /// with sigmoids `s`; the result is in [`Coupling::p`].
    pub fn couple(&mut self, s: &PairSigmoids, pairs: &[(usize, usize)], dec: &[f64]) -> &[f64] {
        let k = self.k;
        for (m, (&(i, j), &f)) in pairs.iter().zip(dec).enumerate() {
            let pij = s.pair_probability(m, f);
            self.r[i * k + j] = pij;
            self.r[j * k + i] = 1.0 - pij;
        }
        let (r, q) = (&self.r, &mut self.q);
        for t in 0..k {
            self.p[t] = 1.0 / k as f64;
            q[t * k + t] = 0.0;
            for j in 0..t {
                q[t * k + t] += r[j * k + t] * r[j * k + t];
                q[t * k + j] = q[j * k + t];
            }
            for j in t + 1..k {
                q[t * k + t] += r[j * k + t] * r[j * k + t];
                q[t * k + j] = -r[j * k + t] * r[t * k + j];
            }
        }
        let eps = 0.005 / k as f64;
        for _ in 0..100.max(k) {
            let mut pqp = 0.0;
            for t in 0..k {
                self.qp[t] = (0..k).map(|j| q[t * k + j] * self.p[j]).sum();
                pqp += self.p[t] * self.qp[t];
            }
            let max_error = self.qp.iter().map(|&v| (v - pqp).abs()).fold(0.0, f64::max);
            if max_error < eps {
                break;
            }
            for t in 0..k {
                let diff = (-self.qp[t] + pqp) / q[t * k + t];
                self.p[t] += diff;
                pqp = (pqp + diff * (diff * q[t * k + t] + 2.0 * self.qp[t]))
                    / (1.0 + diff)
                    / (1.0 + diff);
                for j in 0..k {
                    self.qp[j] = (self.qp[j] + diff * q[t * k + j]) / (1.0 + diff);
                    self.p[j] /= 1.0 + diff;
                }
            }
        }
        &self.p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sigmoid_fits_separable_and_noisy_values() {
        // Decision values whose sign agrees with the label 80 % of the time.
        let dec: Vec<f64> = (0..200).map(|i| (i as f64 - 100.0) / 50.0).collect();
        let pos: Vec<bool> = (0..200)
            .map(|i| if i % 5 == 0 { i < 100 } else { i >= 100 })
            .collect();
        let (a, b) = fit_sigmoid(&dec, &pos);
        assert!(
            a < 0.0,
            "a positive decision means the positive class: A = {a}"
        );
        assert!(b.abs() < 0.3, "balanced classes: B = {b}");
        let s = PairSigmoids {
            a: vec![a],
            b: vec![b],
        };
        let far = s.pair_probability(0, 2.0);
        assert!(far > 0.8 && far < 0.999, "{far}");
        assert!((s.pair_probability(0, 0.0) - 0.5).abs() < 0.08);
    }

    #[test]
    fn coupling_matches_the_pairwise_values_when_they_agree() {
        // Three classes with true probabilities (0.6, 0.3, 0.1): r_ij = p_i / (p_i + p_j).
        let p = [0.6, 0.3, 0.1];
        let pairs = [(0, 1), (0, 2), (1, 2)];
        // Sigmoids A = −1, B = 0 give r = 1 / (1 + exp(−f)), so f = logit(r).
        let s = PairSigmoids {
            a: vec![-1.0; 3],
            b: vec![0.0; 3],
        };
        let dec: Vec<f64> = pairs
            .iter()
            .map(|&(i, j)| {
                let r: f64 = p[i] / (p[i] + p[j]);
                (r / (1.0 - r)).ln()
            })
            .collect();
        let mut c = Coupling::new(3);
        let out = c.couple(&s, &pairs, &dec).to_vec();
        for (o, e) in out.iter().zip(p) {
            assert!((o - e).abs() < 5e-3, "{out:?}");
        }
        assert!((out.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    }
}
