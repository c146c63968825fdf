//! Structures: materials database, component sizing (pressure vessels, shells, fins) and
//! the mass/CG/inertia build-up over the burn (docs/models/structures.md).

pub mod components;
pub mod file;
pub mod mass;
pub mod materials;

pub use components::Component;
pub use file::AirframeFile;
pub use mass::{
    AirframeDesign, Construction, EngineInput, MassModel, MassProperties, PropellantLayout,
    PropellantState, build_vehicle, build_vehicle_unfitted,
};
pub use materials::{Material, MaterialDb};
