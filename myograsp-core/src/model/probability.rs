//! Calibrated class probabilities from one-vs-one decision values, as libsvm computes them:
//! a Platt sigmoid per class pair, fitted on out-of-fold decision values (Lin, Lin & Weng's
//! Newton method), then the pairwise probabilities coupled into one distribution (Wu, Lin &
//! Weng's method 2). The probability of the decided class is the decision's confidence.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::prelude::*;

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
    #[allow(unused_imports)]
    use crate::prelude::*;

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
