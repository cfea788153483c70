//! Inference and the model file: z-scoring → PCA → one-vs-one RBF-SVM (or LDA) compiled for this CPU,
//! calibrated confidence, and the [`Decoder`] that runs one wearer's whole decision path.
//! Fitting lives in [`crate::train`].

pub mod back_end;
pub mod calibrations;
pub mod decoder;
pub mod file;
pub mod grasps;
pub mod report;

// The classifier and the steps that run it per window live in the core.
pub use myograsp_core::model::{
    adapt, aligned, classifier, decision, lda, pca, preprocess, probability, rbf, scaler,
    smoothing, svm,
};

pub use adapt::Adaptation;
pub use back_end::{ClassifierConfig, ClassifierKind};
pub use calibrations::{CalibrationSource, Calibrations};
pub use classifier::{Classifier, CompiledClassifier, Decision};
pub use decoder::{Decoder, RunPlan};
pub use file::{Model, MODEL_FORMAT, MODEL_VERSION};
pub use grasps::{GraspId, GraspTable, HandConfig};
pub use preprocess::PreprocessConfig;
pub use smoothing::{Outcome, Smoother, SmoothingConfig};
