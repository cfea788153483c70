//! A compiled SVM read in place: its support vectors, pair-sum indices and coefficients as
//! `'static` arrays that a build script wrote into a controller's firmware from a model
//! (`embedded/build.rs`). Nothing of them is copied to RAM, so a model of a megabyte runs
//! on a controller with a fraction of that. They are checked as a model file is: lengths,
//! ranges, indices, finite values inside the box.

use super::decision::{Machine, PairSums};
use super::rbf::Blocked;
use super::svm::{CompiledSvm, SvmModel};
use crate::error::Result;
use crate::isa::Isa;
use crate::math::Precision;

/// The arrays of one SVM's compiled form, borrowed for the program's life.
#[derive(Clone, Copy, Debug)]
pub struct StaticSvm {
    /// Support vectors.
    pub count: usize,
    /// The vectors in [`Blocked`]'s layout ([`Blocked::values`]).
    pub blocked: &'static [f32],
    /// [`PairSums::index`].
    pub index: &'static [u32],
    /// [`PairSums::coef32`].
    pub coef: &'static [f32],
    /// [`PairSums::machines`].
    pub machines: &'static [Machine],
}

impl StaticSvm {
    /// The compiled SVM of `model`'s γ, C, classes and dimension over these arrays, in
    /// `f32` ([`Precision::Single`]), with one kernel row. `model`'s own vectors and
    /// machines are not read (a firmware's spec holds none).
    pub fn compile(&self, model: &SvmModel) -> Result<CompiledSvm> {
        model.check_machines(self.machines.iter().map(|m| (m.pos, m.neg)))?;
        let blocked = Blocked::from_static(self.blocked, self.count, model.dim)?;
        let sums = PairSums::from_static(
            self.machines.to_vec(),
            model.c,
            self.index,
            self.coef,
            self.count,
        )?;
        Ok(CompiledSvm::assemble(
            Isa::PORTABLE,
            Precision::Single,
            model.gamma,
            blocked,
            sums,
            1,
            model.classes,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::pair::PairMachine;
    use crate::model::svm::class_pairs;
    use crate::prelude::*;
    use crate::rng::Rng;

    fn leak<T: Clone>(v: &[T]) -> &'static [T] {
        Box::leak(v.to_vec().into_boxed_slice())
    }

    fn model(rng: &mut Rng) -> SvmModel {
        let (dim, count) = (5, 150);
        let machines = class_pairs(3)
            .into_iter()
            .map(|(pos, neg)| {
                let sv: Vec<u32> = (0..40).map(|_| rng.below(count) as u32).collect();
                let coef = sv
                    .iter()
                    .map(|_| match rng.below(3) {
                        0 => 1.5,
                        1 => -1.5,
                        _ => 3.0 * rng.uniform() - 1.5,
                    })
                    .collect();
                PairMachine {
                    pos,
                    neg,
                    sv,
                    coef,
                    rho: 0.1 * rng.normal(),
                }
            })
            .collect();
        SvmModel {
            gamma: 0.3,
            c: 1.5,
            classes: 3,
            dim,
            support_vectors: (0..count * dim).map(|_| rng.normal()).collect(),
            machines,
        }
    }

    fn parts(c: &CompiledSvm) -> StaticSvm {
        StaticSvm {
            count: c.blocked().count(),
            blocked: leak(c.blocked().values()),
            index: leak(c.sums().index()),
            coef: leak(c.sums().coef32()),
            machines: leak(c.sums().machines()),
        }
    }

    #[test]
    fn read_in_place_it_decides_as_compiled_in_f32_to_the_bit() {
        let mut rng = Rng::new(21);
        let m = model(&mut rng);
        m.validate().unwrap();
        let mut owned = m.compile_in(Isa::PORTABLE, Precision::Single);
        let mut stripped = m.clone();
        stripped.support_vectors.clear();
        stripped.machines.clear();
        let mut in_place = parts(&owned).compile(&stripped).unwrap();
        for _ in 0..200 {
            let x: Vec<f64> = (0..m.dim).map(|_| rng.normal()).collect();
            assert_eq!(owned.predict(&x), in_place.predict(&x));
            let bits = |d: &[f64]| d.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(owned.decisions()), bits(in_place.decisions()));
        }
    }

    #[test]
    fn corrupt_arrays_are_errors_naming_what_is_wrong() {
        let mut rng = Rng::new(22);
        let m = model(&mut rng);
        let owned = m.compile_in(Isa::PORTABLE, Precision::Single);
        let good = parts(&owned);
        let err = |p: StaticSvm| p.compile(&m).unwrap_err().to_string();
        let mut index = good.index.to_vec();
        index[3] = 10_000;
        assert!(err(StaticSvm {
            index: leak(&index),
            ..good
        })
        .contains("beyond the 150"));
        assert!(err(StaticSvm {
            blocked: &good.blocked[1..],
            ..good
        })
        .contains("values for 150"));
        let mut coef = good.coef.to_vec();
        coef[0] = f32::NAN;
        assert!(err(StaticSvm {
            coef: leak(&coef),
            ..good
        })
        .contains("outside the box"));
        assert!(err(StaticSvm {
            machines: &good.machines[1..],
            ..good
        })
        .contains("machines"));
        let mut machines = good.machines.to_vec();
        machines[1].free.1 = 1 << 30;
        assert!(err(StaticSvm {
            machines: leak(&machines),
            ..good
        })
        .contains("malformed"));
    }
}
