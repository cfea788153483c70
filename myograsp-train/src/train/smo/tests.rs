//! Tests of the parent module.

use super::work::{in_low, in_up};
use super::*;

/// The dual objective ½ Σᵢⱼ αᵢαⱼyᵢyⱼKᵢⱼ − Σ αᵢ, from the kernel.
fn dual_objective(k: &DenseKernel, y: &[f64], a: &[f64]) -> f64 {
    let n = y.len();
    let mut q = 0.0;
    for i in 0..n {
        for j in 0..n {
            q += a[i] * a[j] * y[i] * y[j] * f64::from(k.row(i)[j]);
        }
    }
    0.5 * q - a.iter().sum::<f64>()
}

/// yG = K(y∘α) − y computed from the kernel, and the maximal KKT violation
/// max_{I_up} −yG + max_{I_low} yG it gives (what the stopping rule bounds).
fn exact_gradient_and_violation(
    k: &DenseKernel,
    y: &[f64],
    alpha: &[f64],
    c: f64,
) -> (Vec<f64>, f64) {
    let n = y.len();
    let yg: Vec<f64> = (0..n)
        .map(|t| {
            (0..n)
                .map(|j| alpha[j] * y[j] * f64::from(k.row(t)[j]))
                .sum::<f64>()
                - y[t]
        })
        .collect();
    let m_up = (0..n)
        .filter(|&t| in_up(alpha[t], y[t], c))
        .map(|t| -yg[t])
        .fold(f64::NEG_INFINITY, f64::max);
    let m_low = (0..n)
        .filter(|&t| in_low(alpha[t], y[t], c))
        .map(|t| yg[t])
        .fold(f64::NEG_INFINITY, f64::max);
    (yg, m_up + m_low)
}

#[test]
fn separable_problem_is_solved_with_margin() {
    // Two clusters on a line; RBF kernel.
    let x: Vec<f64> = vec![-2.0, -1.8, -1.5, -1.2, 1.1, 1.4, 1.9, 2.2];
    let y: Vec<f64> = vec![-1.0, -1.0, -1.0, -1.0, 1.0, 1.0, 1.0, 1.0];
    let g = 0.5;
    let k = DenseKernel::from_fn(8, |i, j| (-g * (x[i] - x[j]).powi(2)).exp());
    let s = solve(
        &k,
        &y,
        SmoParams {
            c: 10.0,
            eps: 1e-6,
            max_iter: 10_000,
            shrinking: true,
            newton: false,
        },
        None,
    );
    assert!(s.converged);
    let f = |v: f64| -> f64 {
        (0..8)
            .map(|i| y[i] * s.alpha[i] * (-g * (x[i] - v).powi(2)).exp())
            .sum::<f64>()
            - s.rho
    };
    for i in 0..8 {
        assert!(y[i] * f(x[i]) > 0.99 - 1e-3, "sample {i}: {}", f(x[i]));
    }
    let balance: f64 = (0..8).map(|i| y[i] * s.alpha[i]).sum();
    assert!(balance.abs() < 1e-9);
    // A warm start from the solution converges immediately to the same answer.
    let w = solve(
        &k,
        &y,
        SmoParams {
            c: 10.0,
            eps: 1e-6,
            max_iter: 10_000,
            shrinking: true,
            newton: false,
        },
        Some(&s.alpha),
    );
    assert!(w.iterations <= 1, "{}", w.iterations);
}

#[test]
fn shrinking_reaches_the_same_optimum() {
    // Two overlapping 2-D clouds, so many multipliers end at C and many at 0: the case
    // shrinking acts on. Deterministic pseudo-random points.
    let mut rng = crate::rng::Rng::new(7);
    let n = 600;
    let mut pts = Vec::with_capacity(n);
    let mut y = Vec::with_capacity(n);
    for t in 0..n {
        let s = if t % 2 == 0 { 1.0 } else { -1.0 };
        pts.push((rng.normal() + 0.6 * s, rng.normal() - 0.3 * s));
        y.push(s);
    }
    let g = 0.8;
    let k = DenseKernel::from_fn(n, |i, j| {
        let (a, b) = (pts[i], pts[j]);
        (-g * ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2))).exp()
    });
    let dual = |a: &[f64]| dual_objective(&k, &y, a);
    for c in [0.5, 4.0, 64.0] {
        let run = |shrinking| {
            solve(
                &k,
                &y,
                SmoParams {
                    c,
                    eps: 1e-4,
                    max_iter: 1_000_000,
                    shrinking,
                    newton: false,
                },
                None,
            )
        };
        let (full, shrunk) = (run(false), run(true));
        assert!(full.converged && shrunk.converged);
        assert_eq!(full.compactions, 0);
        if c == 64.0 {
            assert!(
                shrunk.compactions > 0,
                "the working set was never compacted"
            );
        }
        let (df, ds) = (dual(&full.alpha), dual(&shrunk.alpha));
        assert!(
            (df - ds).abs() <= 1e-4 * df.abs().max(1.0),
            "C={c}: {df} vs {ds}"
        );
        assert!(
            (full.rho - shrunk.rho).abs() < 1e-2,
            "C={c}: ρ {} vs {}",
            full.rho,
            shrunk.rho
        );
        let balance: f64 = (0..n).map(|i| y[i] * shrunk.alpha[i]).sum();
        assert!(balance.abs() < 1e-9);
        // The shrunk solution satisfies the stopping rule on the whole problem.
        let (_, violation) = exact_gradient_and_violation(&k, &y, &shrunk.alpha, c);
        assert!(violation < 1e-4 + 1e-9, "C={c}: violation {violation}");
    }
}

#[test]
fn a_continued_solve_reuses_the_gradient_and_reaches_the_same_optimum() {
    // Two overlapping classes; C walked upwards as the search does.
    let mut rng = crate::rng::Rng::new(17);
    let n = 120;
    let y: Vec<f64> = (0..n)
        .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    let x: Vec<[f64; 3]> = (0..n)
        .map(|i| [y[i] * 0.7 + rng.normal(), rng.normal(), rng.normal()])
        .collect();
    let k = DenseKernel::from_fn(n, |i, j| {
        let d: f64 = (0..3).map(|t| (x[i][t] - x[j][t]).powi(2)).sum();
        (-0.3 * d).exp()
    });
    let p = |c: f64| SmoParams {
        c,
        eps: 1e-6,
        max_iter: 1_000_000,
        shrinking: true,
        newton: false,
    };
    for (c_low, c_high, scaled_start) in [(0.5, 8.0, false), (0.01, 0.16, true)] {
        let low = solve(&k, &y, p(c_low), None);
        let cont = solve_from(&k, &y, p(c_high), &low);
        let warm = solve(&k, &y, p(c_high), Some(&low.alpha));
        let cold = solve(&k, &y, p(c_high), None);
        assert!(cont.converged && warm.converged && cold.converged);
        // The reused gradient equals a fresh start's to rounding, so both runs reach the same
        // optimum: the same dual objective as a fresh start's (to the tolerance's order).
        let objective = |a: &[f64]| dual_objective(&k, &y, a);
        // Which start the continued solve took: low's α scaled to the new C when its objective
        // is lower (the second pair of C), low's α as it stands otherwise (the first).
        let scaled: Vec<f64> = low.alpha.iter().map(|a| a * c_high / c_low).collect();
        assert_eq!(objective(&scaled) < objective(&low.alpha), scaled_start);
        let (oc, ow, o0) = (
            objective(&cont.alpha),
            objective(&warm.alpha),
            objective(&cold.alpha),
        );
        assert!(
            (oc - ow).abs() < 1e-6 * ow.abs() && (oc - o0).abs() < 1e-5 * o0.abs(),
            "{oc} {ow} {o0}"
        );
        // Every solution's gradient is exact (checked against the kernel).
        for s in [&low, &cont, &cold] {
            let (g, _) = exact_gradient_and_violation(&k, &y, &s.alpha, c_high);
            for t in 0..n {
                assert!((g[t] - s.yg[t]).abs() < 1e-9, "{} vs {}", g[t], s.yg[t]);
            }
        }
        assert!(
            (cont.rho - cold.rho).abs() < 1e-3,
            "{} {}",
            cont.rho,
            cold.rho
        );
    }
}

#[test]
fn newton_steps_reach_the_same_optimum_in_fewer_iterations() {
    // Overlapping classes, a wide kernel and a large C: the badly conditioned dual that SMO
    // crawls on.
    let mut rng = crate::rng::Rng::new(23);
    let n = 400;
    let y: Vec<f64> = (0..n)
        .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    let x: Vec<[f64; 4]> = (0..n)
        .map(|i| {
            [
                y[i] * 0.5 + rng.normal(),
                rng.normal(),
                y[i] * 0.3 + rng.normal(),
                rng.normal(),
            ]
        })
        .collect();
    let k = DenseKernel::from_fn(n, |i, j| {
        let d: f64 = (0..4).map(|t| (x[i][t] - x[j][t]).powi(2)).sum();
        (-0.05 * d).exp()
    });
    let objective = |a: &[f64]| dual_objective(&k, &y, a);
    for c in [64.0, 4096.0] {
        let run = |newton| {
            solve(
                &k,
                &y,
                SmoParams {
                    c,
                    eps: 1e-3,
                    max_iter: 10_000_000,
                    shrinking: true,
                    newton,
                },
                None,
            )
        };
        let (plain, fast) = (run(false), run(true));
        println!(
            "C={c}: {} iterations, {} Newton steps; {} without",
            fast.iterations, fast.newton_steps, plain.iterations
        );
        assert!(plain.converged && fast.converged);
        assert_eq!(plain.newton_steps, 0);
        assert!(fast.newton_steps > 0, "C={c}: no Newton step was taken");
        assert!(
            fast.iterations * 3 < plain.iterations * if c > 1000.0 { 1 } else { 2 },
            "C={c}: {} iterations with Newton steps, {} without",
            fast.iterations,
            plain.iterations
        );
        let (op, of) = (objective(&plain.alpha), objective(&fast.alpha));
        assert!((op - of).abs() <= 1e-4 * op.abs(), "C={c}: {op} vs {of}");
        // Feasible, with an exact gradient, and optimal by the stopping rule.
        let balance: f64 = (0..n).map(|i| y[i] * fast.alpha[i]).sum();
        assert!(balance.abs() < 1e-9 * c, "C={c}: yᵀα = {balance}");
        assert!(fast.alpha.iter().all(|&a| (0.0..=c).contains(&a)));
        let (yg, violation) = exact_gradient_and_violation(&k, &y, &fast.alpha, c);
        for t in 0..n {
            assert!((yg[t] - fast.yg[t]).abs() < 1e-6 * c, "C={c}: gradient {t}");
        }
        assert!(violation < 1e-3 + 1e-6, "C={c}: violation {violation}");
        assert!(
            (plain.rho - fast.rho).abs() < 1e-2,
            "C={c}: ρ {} vs {}",
            plain.rho,
            fast.rho
        );
    }
}

#[test]
fn a_kernel_from_cached_distances_is_the_kernel_of_the_rows_to_the_bit() {
    let mut rng = crate::rng::Rng::new(5);
    // About 140 samples in the subset: rows past the first block of columns, whose lower
    // part `rbf` copies from the rows above instead of computing it.
    let (n, dim) = (300, 7);
    let x: Vec<Vec<f64>> = (0..n)
        .map(|_| (0..dim).map(|_| 2.0 * rng.normal()).collect())
        .collect();
    let rows: Vec<&[f64]> = x.iter().map(|r| r.as_slice()).collect();
    let distances = Distances::of(&rows);
    // A subset in runs and single samples, as a class pair's samples are.
    let idx: Vec<usize> = (0..n).filter(|i| i % 7 < 3 || i % 11 == 0).collect();
    let sub: Vec<&[f64]> = idx.iter().map(|&i| rows[i]).collect();
    for gamma in [2f64.powi(-13), 0.05, 3.0] {
        let want = DenseKernel::rbf(&sub, gamma);
        let got = DenseKernel::rbf_from_distances(&distances, &idx, gamma);
        assert_eq!(got.len(), idx.len());
        for i in 0..idx.len() {
            let (a, b) = (want.row(i), got.row(i));
            assert!(
                a.iter().zip(b).all(|(p, q)| p.to_bits() == q.to_bits()),
                "γ {gamma}, row {i}"
            );
        }
    }
}

#[test]
fn compacting_twice_keeps_each_kept_samples_kernel_entries() {
    // The first compaction copies from the caller's kernel, the second compacts its own
    // buffer in place.
    let n = 37;
    let k = DenseKernel::from_fn(n, |i, j| ((i * 31 + j * 17) % 101) as f64 / 100.0);
    let (y, alpha, yg) = (vec![1.0; n], vec![0.0; n], vec![-1.0; n]);
    let (mut a, mut g) = (alpha.clone(), yg.clone());
    let mut w = Work::full(&k, &y, &alpha, &yg, 1.0);
    for dropped in [[3usize, 5, 30], [0, 1, 20]] {
        for l in dropped {
            w.is_active[l] = false;
            w.active -= 1;
        }
        w = w.compact(&mut a, &mut g);
        let m = w.len();
        for r in 0..m {
            for col in 0..m {
                assert_eq!(w.kernel().row(r)[col], k.row(w.ids[r])[w.ids[col]]);
            }
        }
    }
    assert_eq!(w.len(), n - 6);
    // Its buffer becomes this thread's spare, which the next compaction from a full kernel
    // fills from empty.
    w.recycle();
    let mut w = Work::full(&k, &y, &alpha, &yg, 1.0);
    w.is_active[36] = false;
    w.active -= 1;
    let w = w.compact(&mut a, &mut g);
    assert_eq!(w.kernel().row(35)[0], k.row(35)[0]);
    assert_eq!(w.kernel().data.len(), 36 * 36);
}
