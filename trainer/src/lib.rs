//! The MIPNet trainer's data side: aligned training tiles cut from
//! materials, and their augmentation by the eight symmetries of the square.

pub mod augment;
pub mod tiles;
