#![warn(missing_docs)]
//! sable: a discrete element method engine.
//!
//! This crate is the engine: particle state, field forces, integration schemes, exact solutions and the
//! lecture's exercises as pure computations. It does no I/O; the `sable` command (crate `sable-cli`) reads
//! arguments and writes tables, JSON, CSV and plots.
//!
//! Data flows one way: a [`System`] (particles in a [`ForceField`]) is advanced by an [`Integrator`]
//! using one [`Scheme`]; a [`Simulation`] runs that loop with its checks, checkpoints and [`Output`]s
//! ([`run`]); [`exercise`] and [`convergence`] drive it and compare with [`exact`] solutions. SI units
//! throughout. `docs/ARCHITECTURE.md` is the map: the modules, one step in the order the code does it, and
//! where to change what.
//!
//! One step of the default scheme (`leapfrog-dkd`), in the order the code does it:
//! 1. drift half a step, `x += v Δt/2` ([`integrate`]; with contacts the previous step already did it and
//!    tested the neighbour list's rebuild criterion there);
//! 2. evaluate the forces at `x_{n+½}`: the fields' position part ([`field`]); the contacts
//!    ([`granular::Contacts::evaluate`]): the neighbour list rebuilt if needed ([`neighbor`], periodic
//!    images from [`domain`]), the pairs the force law says touch ([`contact::ForceLaw::touches`]) resolved
//!    in batches by the kernel ([`kernel`], the one formula [`contact::resolve_core`], cohesion from
//!    [`cohesion`], rolling torques from [`rolling`]), each wall through its one query
//!    ([`wall::Wall::contact`]); then the body forces and torques ([`field::BodyForce`]);
//! 3. kick `v` (implicit midpoint for drag and the magnetic force) and `ω`, drift half a step, check
//!    finiteness and the domain, and drift on to the next evaluation point, in one pass;
//! 4. in [`run`]: the health check ([`System::health`], [`EnergyWatch`]), the outputs, checkpoints
//!    ([`checkpoint`], bytes by [`codec`]).

pub mod checkpoint;
pub mod coarse;
pub mod codec;
pub mod cohesion;
pub mod constants;
pub mod contact;
pub mod convergence;
pub mod decompose;
pub mod domain;
pub mod error;
pub mod exact;
pub mod exercise;
pub mod field;
pub mod granular;
pub mod integrate;
pub mod kernel;
pub mod material;
pub mod measure;
pub mod mesh;
pub mod neighbor;
pub mod order;
pub mod outlet;
pub mod par;
pub mod placement;
pub mod rolling;
pub mod run;
pub mod state;
pub mod system;
pub mod verify;
pub mod wall;

pub use error::ParamError;
pub use field::{FixedCharge, Fluid, ForceField};
pub use integrate::{Energy, Integrator, Scheme};
pub use run::{Output, RunEnd, Simulation, Source};
pub use state::{ParticleInit, Particles};
pub use system::{EnergyWatch, Failure, System, Tally};
