//! Linear discriminant analysis: class means, one pooled (shrunk) covariance and class
//! priors, decided in the covariance's whitened space. The model is a few hundred numbers
//! and one decision is two small triangular solves' worth of multiply-adds, so it fits any
//! controller; its class means adapt in closed form ([`CompiledLda::learn`]).
//!
//! With Σ = L Lᵀ (Cholesky) and z = L⁻¹x, mₖ = L⁻¹μₖ, the discriminant of class k is
//! mₖ·z − ½|mₖ|² + ln πₖ — the same as scikit-learn's xᵀΣ⁻¹μₖ − ½μₖᵀΣ⁻¹μₖ + ln πₖ with the
//! constant ½xᵀΣ⁻¹x dropped — and the posteriors are their softmax.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::prelude::*;

/// Prior weight of the stored class means in unsupervised adaptation, in windows per class:
/// a class's mean moves toward the session's as its posterior mass passes this. Chosen by
/// measurement (docs/cross-session.md): of 50, 100, 200 and 1 000 windows, 100 was best on
/// unibo-inail and within 0.1 point of the best on myo-armband.
pub const EM_PRIOR_WINDOWS: f64 = 100.0;
/// The posterior a decision needs for its class to learn from the window.
pub const EM_MIN_POSTERIOR: f64 = 0.5;
/// The most posterior mass a class mean counts, in windows: older windows fade.
pub const EM_MEMORY_WINDOWS: f64 = 2400.0;

/// A fitted LDA, as stored in the model file (in the front end's output space).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LdaModel {
    /// Number of classes.
    pub classes: usize,
    /// Input dimension (the front end's output).
    pub dim: usize,
    /// Class means, row-major (classes × dim).
    pub means: Vec<f64>,
    /// Pooled within-class covariance after shrinkage, row-major (dim × dim), symmetric.
    pub covariance: Vec<f64>,
    /// Class priors (sum 1).
    pub priors: Vec<f64>,
    /// The shrinkage of each class's covariance toward a scaled identity (Ledoit–Wolf's,
    /// or the fixed value configured), for reports.
    pub shrinkage: Vec<f64>,
    /// Unsupervised adaptation's prior weight of the stored means, windows per class.
    #[serde(default = "default_em_prior")]
    pub em_prior_windows: f64,
    /// A labelled refit's weight of the session's class means (the stored ones weigh the
    /// rest).
    #[serde(default = "default_mean_weight")]
    pub labelled_mean_weight: f64,
    /// A labelled refit's weight of the session's covariance.
    #[serde(default = "default_covariance_weight")]
    pub labelled_covariance_weight: f64,
}

/// The default of [`LdaModel::labelled_mean_weight`].
pub const LABELLED_MEAN_WEIGHT: f64 = 0.8;
/// The default of [`LdaModel::labelled_covariance_weight`].
pub const LABELLED_COVARIANCE_WEIGHT: f64 = 0.3;

fn default_em_prior() -> f64 {
    EM_PRIOR_WINDOWS
}

fn default_mean_weight() -> f64 {
    LABELLED_MEAN_WEIGHT
}

fn default_covariance_weight() -> f64 {
    LABELLED_COVARIANCE_WEIGHT
}

impl LdaModel {
    /// Checks shapes and values: finite, priors positive and summing to 1, the covariance
    /// symmetric and positive definite.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::data("model LDA", m));
        let (k, d) = (self.classes, self.dim);
        if k < 2 || d == 0 || d > 100_000 {
            return bad(format!("{k} classes of dimension {d}"));
        }
        if self.means.len() != k * d
            || self.covariance.len() != d * d
            || self.priors.len() != k
            || self.shrinkage.len() > k
        {
            return bad(format!(
                "{} means, {} covariance values, {} priors for {k} classes × {d}",
                self.means.len(),
                self.covariance.len(),
                self.priors.len()
            ));
        }
        if self
            .means
            .iter()
            .chain(&self.covariance)
            .chain(&self.priors)
            .any(|v| !v.is_finite() || v.abs() > 1e30)
        {
            return bad("non-finite or huge values".into());
        }
        if self.priors.iter().any(|&p| p <= 0.0)
            || (self.priors.iter().sum::<f64>() - 1.0).abs() > 1e-6
        {
            return bad("priors must be positive and sum to 1".into());
        }
        if !(self.em_prior_windows.is_finite() && self.em_prior_windows >= 1.0) {
            return bad(format!(
                "em_prior_windows {} is below 1",
                self.em_prior_windows
            ));
        }
        for (name, w) in [
            ("labelled_mean_weight", self.labelled_mean_weight),
            (
                "labelled_covariance_weight",
                self.labelled_covariance_weight,
            ),
        ] {
            if !(0.0..=1.0).contains(&w) {
                return bad(format!("{name} {w} is outside 0..=1"));
            }
        }
        for i in 0..d {
            for j in 0..i {
                let (a, b) = (self.covariance[i * d + j], self.covariance[j * d + i]);
                if (a - b).abs() > 1e-9 * (a.abs() + b.abs()).max(1e-300) {
                    return bad(format!("covariance is not symmetric at ({i}, {j})"));
                }
            }
        }
        cholesky(&self.covariance, d).map(|_| ())
    }

    /// Compiles for prediction (the model must pass [`Self::validate`]).
    pub fn compile(&self) -> Result<CompiledLda> {
        let (k, d) = (self.classes, self.dim);
        let chol = cholesky(&self.covariance, d)?;
        let mut means = vec![0.0; k * d];
        for c in 0..k {
            forward_solve(
                &chol,
                d,
                &self.means[c * d..(c + 1) * d],
                &mut means[c * d..(c + 1) * d],
            );
        }
        let log_prior: Vec<f64> = self.priors.iter().map(|p| p.ln()).collect();
        let mut lda = CompiledLda {
            classes: k,
            dim: d,
            chol,
            stored: means.clone(),
            means,
            log_prior,
            bias: vec![0.0; k],
            mass: vec![0.0; k],
            em_prior: self.em_prior_windows,
            z: vec![0.0; d],
            scores: vec![0.0; k],
            posterior: vec![0.0; k],
        };
        lda.refresh_bias();
        Ok(lda)
    }
}

/// The lower Cholesky factor of a symmetric positive-definite `d × d` matrix (row-major).
pub fn cholesky(a: &[f64], d: usize) -> Result<Vec<f64>> {
    let mut l = vec![0.0; d * d];
    for i in 0..d {
        for j in 0..=i {
            let mut s = a[i * d + j];
            for k in 0..j {
                s -= l[i * d + k] * l[j * d + k];
            }
            if i == j {
                // Relative to the diagonal, so a tiny but well-conditioned scale passes.
                if s.is_nan() || s <= 1e-12 * a[i * d + i].abs() || s <= 0.0 {
                    return Err(Error::data(
                        "model LDA",
                        format!("covariance is not positive definite (pivot {i})"),
                    ));
                }
                l[i * d + i] = s.sqrt();
            } else {
                l[i * d + j] = s / l[j * d + j];
            }
        }
    }
    Ok(l)
}

/// Solves L z = x for lower-triangular `l` (row-major, `d × d`).
fn forward_solve(l: &[f64], d: usize, x: &[f64], z: &mut [f64]) {
    for i in 0..d {
        let row = &l[i * d..i * d + i];
        let s: f64 = row.iter().zip(&z[..i]).map(|(a, b)| a * b).sum();
        z[i] = (x[i] - s) / l[i * d + i];
    }
}

/// An [`LdaModel`] compiled for prediction: the Cholesky factor, the whitened means and
/// buffers, owned; nothing allocates per decision.
#[derive(Clone, Debug)]
pub struct CompiledLda {
    classes: usize,
    dim: usize,
    chol: Vec<f64>,
    /// Whitened class means as stored, for a new session.
    stored: Vec<f64>,
    /// Whitened class means in use (moved by [`Self::learn`]).
    means: Vec<f64>,
    log_prior: Vec<f64>,
    bias: Vec<f64>,
    /// Posterior mass learnt per class this session.
    mass: Vec<f64>,
    em_prior: f64,
    z: Vec<f64>,
    scores: Vec<f64>,
    posterior: Vec<f64>,
}

impl CompiledLda {
    fn refresh_bias(&mut self) {
        let d = self.dim;
        for c in 0..self.classes {
            let m = &self.means[c * d..(c + 1) * d];
            self.bias[c] = self.log_prior[c] - 0.5 * m.iter().map(|v| v * v).sum::<f64>();
        }
    }

    /// The class of an input (already through the front end); its discriminants and
    /// posteriors are kept for [`Self::scores`] and [`Self::posteriors`].
    pub fn predict(&mut self, x: &[f64]) -> usize {
        let d = self.dim;
        forward_solve(&self.chol, d, x, &mut self.z);
        let mut best = 0;
        for c in 0..self.classes {
            let m = &self.means[c * d..(c + 1) * d];
            let s = m.iter().zip(&self.z).map(|(a, b)| a * b).sum::<f64>() + self.bias[c];
            self.scores[c] = s;
            // Strictly greater: ties go to the lower class, as an argmax does.
            if s > self.scores[best] {
                best = c;
            }
        }
        let top = self.scores[best];
        let mut total = 0.0;
        for (p, &s) in self.posterior.iter_mut().zip(&self.scores) {
            *p = libm::exp(s - top);
            total += *p;
        }
        // total ≥ 1 (the top class contributes exp(0)), unless a score was NaN.
        let total = if total.is_finite() && total >= 1.0 {
            total
        } else {
            f64::INFINITY
        };
        self.posterior.iter_mut().for_each(|p| *p /= total);
        best
    }

    /// Unsupervised adaptation after a decision ([`Self::predict`] on the same window): one
    /// causal, decision-directed EM step. Only the decided class k learns, by its posterior
    /// pₖ, when pₖ ≥ [`EM_MIN_POSTERIOR`]: mₖ ← mₖ + pₖ (z − mₖ) / (τ + nₖ), with nₖ the
    /// posterior mass it has learnt this session (at most [`EM_MEMORY_WINDOWS`], so the mean
    /// keeps following a slow drift) and τ the stored mean's weight in windows. Soft EM
    /// over every class would pull each class's mean toward whatever the wearer holds: over
    /// a long grasp, small posteriors add up.
    pub fn learn(&mut self) {
        let d = self.dim;
        let Some(c) =
            (0..self.classes).max_by(|&a, &b| self.posterior[a].total_cmp(&self.posterior[b]))
        else {
            return;
        };
        let p = self.posterior[c];
        if p.is_nan() || p < EM_MIN_POSTERIOR {
            return;
        }
        self.mass[c] = (self.mass[c] + p).min(EM_MEMORY_WINDOWS);
        let w = p / (self.em_prior + self.mass[c]);
        for (m, &z) in self.means[c * d..(c + 1) * d].iter_mut().zip(&self.z) {
            *m += w * (z - *m);
        }
        let m = &self.means[c * d..(c + 1) * d];
        self.bias[c] = self.log_prior[c] - 0.5 * m.iter().map(|v| v * v).sum::<f64>();
    }

    /// Starts a new session: the means return to the stored ones.
    pub fn new_session(&mut self) {
        self.means.copy_from_slice(&self.stored);
        self.mass.iter_mut().for_each(|m| *m = 0.0);
        self.refresh_bias();
    }

    /// Each class's discriminant for the latest prediction.
    pub fn scores(&self) -> &[f64] {
        &self.scores
    }

    /// Each class's posterior probability for the latest prediction.
    pub fn posteriors(&self) -> &[f64] {
        &self.posterior
    }

    /// Input dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of classes.
    pub fn classes(&self) -> usize {
        self.classes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> LdaModel {
        LdaModel {
            classes: 3,
            dim: 2,
            means: vec![0.0, 0.0, 2.0, 0.0, 0.0, 2.0],
            covariance: vec![1.0, 0.3, 0.3, 0.5],
            priors: vec![0.5, 0.25, 0.25],
            shrinkage: vec![0.1; 3],
            em_prior_windows: 10.0,
            labelled_mean_weight: LABELLED_MEAN_WEIGHT,
            labelled_covariance_weight: LABELLED_COVARIANCE_WEIGHT,
        }
    }

    /// sklearn's form: xᵀΣ⁻¹μₖ − ½μₖᵀΣ⁻¹μₖ + ln πₖ, with Σ⁻¹ written out for 2 × 2.
    fn direct(m: &LdaModel, x: [f64; 2]) -> Vec<f64> {
        let [a, b, _, d] = [
            m.covariance[0],
            m.covariance[1],
            m.covariance[2],
            m.covariance[3],
        ];
        let det = a * d - b * b;
        let inv = [d / det, -b / det, -b / det, a / det];
        let q = |u: [f64; 2], v: [f64; 2]| {
            u[0] * (inv[0] * v[0] + inv[1] * v[1]) + u[1] * (inv[2] * v[0] + inv[3] * v[1])
        };
        (0..3)
            .map(|k| {
                let mu = [m.means[2 * k], m.means[2 * k + 1]];
                q(x, mu) - 0.5 * q(mu, mu) + m.priors[k].ln() - 0.5 * q(x, x)
            })
            .collect()
    }

    #[test]
    fn decides_as_the_direct_formula() {
        let m = model();
        m.validate().unwrap();
        let mut lda = m.compile().unwrap();
        for x in [[0.1, -0.2], [1.7, 0.4], [-0.3, 2.5], [1.0, 1.0]] {
            let class = lda.predict(&x);
            let want = direct(&m, x);
            let top = (0..3).max_by(|&i, &j| want[i].total_cmp(&want[j])).unwrap();
            assert_eq!(class, top, "{x:?}");
            let norm: f64 = want.iter().map(|s| (s - want[top]).exp()).sum();
            for (p, s) in lda.posteriors().iter().zip(&want) {
                assert!((p - (s - want[top]).exp() / norm).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn corrupt_models_are_errors() {
        let mut m = model();
        m.covariance = vec![1.0, 2.0, 2.0, 1.0]; // indefinite
        assert!(m.validate().unwrap_err().to_string().contains("positive"));
        let mut m = model();
        m.covariance[1] = 0.4;
        assert!(m.validate().unwrap_err().to_string().contains("symmetric"));
        let mut m = model();
        m.priors = vec![0.5, 0.5, 0.5];
        assert!(m.validate().is_err());
        let mut m = model();
        m.means.pop();
        assert!(m.validate().is_err());
        let mut m = model();
        m.means[0] = f64::NAN;
        assert!(m.validate().is_err());
    }

    #[test]
    fn em_follows_a_shifted_session_and_forgets_it_at_a_new_one() {
        let m = model();
        let mut lda = m.compile().unwrap();
        // Class 1's windows arrive shifted by +1 along x; after many, the boundary
        // follows: a point at the shifted mean is class 1 with high confidence.
        let mut rng = crate::rng::Rng::new(3);
        for _ in 0..2000 {
            let x = [3.0 + 0.3 * rng.normal(), 0.3 * rng.normal()];
            lda.predict(&x);
            lda.learn();
        }
        lda.predict(&[3.0, 0.0]);
        let adapted = lda.posteriors()[1];
        lda.new_session();
        lda.predict(&[3.0, 0.0]);
        let stored = lda.posteriors()[1];
        assert!(adapted > stored && adapted > 0.99, "{adapted} vs {stored}");
    }

    #[test]
    fn a_long_grasp_moves_only_its_own_class() {
        let m = model();
        let mut lda = m.compile().unwrap();
        let before: Vec<f64> = lda.means.clone();
        let mut rng = crate::rng::Rng::new(4);
        for _ in 0..5000 {
            lda.predict(&[3.0 + 0.2 * rng.normal(), 0.2 * rng.normal()]);
            lda.learn();
        }
        assert_eq!(lda.means[..2], before[..2], "class 0 did not learn");
        assert_eq!(lda.means[4..], before[4..], "class 2 did not learn");
        assert_ne!(lda.means[2..4], before[2..4], "class 1 did");
    }
}
