//! The learned transition cost: input features, the int8 network, its
//! weights file, the compiled-in networks and their golden vectors.
//!
//! * [`features`]: what the network sees (`x_start ⊕ x_goal ⊕ params`, or the
//!   goal in the start's frame);
//! * [`format`]: the weights file (postcard, zero-copy, checksummed) and its
//!   validation into [`Weights`];
//! * [`kernel`]: the int8 operators and the one rounding rule;
//! * [`mlp`]: the forward pass, [`Mlp::predict`] and [`Mlp::predict_batch`];
//! * [`simd`]: the x86-64 SIMD kernels, chosen at run time ([`Kernel`]);
//! * [`embedded`]: the committed networks (feature `embedded-weights`);
//! * [`golden`]: bit-exact regression vectors, checked on host and firmware.
//!
//! ```
//! # #[cfg(feature = "embedded-weights")] {
//! use l4kde_core::nn::{embedded, features::Featurize, FeatureVec};
//! use l4kde_core::system::dubins::DubinsCar;
//! let mlp = embedded::dubins().unwrap();
//! let car = DubinsCar::default();
//! let mut x: FeatureVec = [0.0; 16];
//! car.features(mlp.features(), &[0.0, 0.0, 0.0], &[2.0, 0.0, 0.0], &mut x);
//! let cost = mlp.predict(&x);
//! assert!(cost > 1.0 && cost < 4.0, "{cost}");
//! # }
//! ```

#[cfg(feature = "embedded-weights")]
pub mod embedded;
pub mod features;
pub mod format;
pub mod golden;
pub mod kernel;
pub mod mlp;
pub mod simd;

pub use format::{Weights, WeightsError, MAX_LAYERS, MAX_WIDTH};
pub use mlp::{FeatureVec, Mlp};
pub use simd::{Kernel, KernelUnavailable};
