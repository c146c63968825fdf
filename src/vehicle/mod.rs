//! The vehicle as a whole: the assembly of an airframe and an engine history into a flyable
//! vehicle ([`assembly`]), the vehicle file that describes a rocket for flight ([`file`]), and the recorded flights'
//! comparison data ([`recorded`]).

pub mod assembly;
pub mod atmosphere;

pub mod file;
pub mod import;

pub mod recorded;
pub(crate) mod seeds;
