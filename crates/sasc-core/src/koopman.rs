//! Learned dynamics by EDMD (Koopman operator approximation), Section 3.1 of
//! the paper: a [`Basis`] of observables with analytic Jacobians, the
//! streaming fitter [`Edmd`], and the fitted [`KoopmanModel`].

mod basis;
mod edmd;
mod kernel;
mod model;

pub use basis::{basis_by_name, Basis, PaperBasis, PAPER_DIM};
pub use edmd::{Edmd, SparsityReport};
pub use model::{FitMeta, KoopmanModel, ModelInput, Workspace};
