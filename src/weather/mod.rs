//! The weather: a user atmosphere from a sounding or reanalysis profile of pressure,
//! temperature and wind against altitude (docs/models/weather.md), beside US76.

pub mod netcdf;
pub mod profile;
pub mod reanalysis;

pub use profile::{Profile, ProfileEarth};
