//! The trained classifier and what runs it per window: z-scoring and PCA
//! ([`preprocess`]), the one-vs-one RBF SVM ([`svm`], its kernel rows [`rbf`] and pair
//! sums [`decision`]) or linear discriminant analysis ([`lda`]), calibrated confidence
//! ([`probability`]), unsupervised adaptation
//! ([`adapt`]) and decision smoothing ([`smoothing`]). Fitting them from recordings is the
//! host's (`myograsp::train`).

pub mod adapt;
pub mod aligned;
pub mod back_end;
pub mod classifier;
pub mod decision;
pub mod in_place;
pub mod lda;
pub mod pair;
pub mod pca;
pub mod preprocess;
pub mod probability;
pub mod rbf;
pub mod scaler;
pub mod smoothing;
pub mod store;
pub mod svm;

pub use adapt::Adaptation;
pub use classifier::{BackEnd, Classifier, CompiledClassifier, Decision};
pub use preprocess::PreprocessConfig;
pub use smoothing::{Outcome, Smoother, SmoothingConfig};
