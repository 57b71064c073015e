//! sasc-core: safety-aware shared control of a lunar lander, in pure Rust.
//!
//! Rooms (see the repository README, "Architecture"):
//! - [`scene`]: the plain types every room shares (state, action, circles, the
//!   safety context the autonomy sees);
//! - [`layout`], [`lander`], [`env`], [`batch`]: the rapier2d world and episodes;
//! - [`koopman`], [`cost`], [`sac`], [`allocator`], [`shared`]: the safety autonomy;
//! - [`options`]: the controller's options by name (the serde form of its configs);
//! - [`mlp`]: inference of behaviour-cloned policies exported from torch;
//! - [`error`]: the one error enum; [`limits`]: the documented input limits.

pub mod allocator;
pub mod batch;
pub mod cost;
pub mod env;
pub mod error;
pub mod koopman;
pub mod lander;
pub mod layout;
pub mod limits;
pub mod mlp;
pub mod options;
pub mod pool;
pub mod rng;
pub mod rollout;
pub mod sac;
pub mod scene;
pub mod shared;

pub use error::{Result, SascError};
pub use scene::{Action, Circle, SafetyContext, State, ACTION_DIM, STATE_DIM};
