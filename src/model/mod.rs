//! Inference and the model file: z-scoring → PCA → one-vs-one RBF-SVM compiled for this CPU,
//! calibrated confidence, and the [`Decoder`] that runs one wearer's whole decision path.
//! Fitting lives in [`crate::train`].

pub mod adapt;
pub mod aligned;
pub mod calibrations;
pub mod classifier;
pub mod decision;
pub mod decoder;
pub mod file;
pub mod grasps;
pub mod pca;
pub mod preprocess;
pub mod probability;
pub mod rbf;
pub mod report;
pub mod scaler;
pub mod smoothing;
pub mod svm;

pub use adapt::Adaptation;
pub use calibrations::{CalibrationSource, Calibrations};
pub use classifier::{Classifier, CompiledClassifier, Decision};
pub use decoder::{Decoder, RunPlan};
pub use file::{Model, MODEL_FORMAT, MODEL_VERSION};
pub use grasps::{GraspId, GraspTable, HandConfig};
pub use preprocess::PreprocessConfig;
pub use smoothing::{Outcome, Smoother, SmoothingConfig};
