//! EnergyPlus weather files and the weather variation that training runs on.
//!
//! [`Epw`] reads an EPW file without losing a byte: writing an unchanged file
//! gives the same bytes back, and a changed field is the only field that
//! changes. [`Variation`] perturbs the dry-bulb temperature with an
//! Ornstein–Uhlenbeck process seeded per episode (the approach of Sinergym),
//! keeping relative humidity and so moving the dew point with it, and can
//! scale the solar radiation.
//!
//! No tokio, no tch: the binary decides when and where a perturbed file is
//! written.

mod epw;
mod variation;

pub use epw::{Epw, EpwError, Field, Record};
pub use variation::{dew_point, OrnsteinUhlenbeck, Variation};
