//! The classifier: z-scoring → PCA → one-vs-one RBF-SVM, the grouped grid search and
//! cross-validation that choose and judge it, and the model file that carries it.

pub mod adapt;
pub mod aligned;
pub mod checkpoint;
pub mod classifier;
pub mod decision;
pub mod decoder;
pub mod file;
pub mod folds;
pub mod isa;
pub mod metrics;
pub mod pca;
pub mod preprocess;
pub mod probability;
pub mod rbf;
pub mod report;
pub mod scaler;
pub mod search;
pub mod smo;
pub mod svm;
pub mod train;

pub use adapt::{Adaptation, KeepTraining};
pub use classifier::Classifier;
pub use decoder::{Decision, Decoder};
pub use file::{Model, MODEL_FORMAT, MODEL_VERSION};
pub use preprocess::PreprocessConfig;
pub use search::{GridConfig, GridPreset};
pub use train::{train, TrainOptions};
