//! The data types that several layers read, with no computation: the table's columns
//! ([`columns`]) and `summary.json` ([`summary`]), written and read by the same structs.

pub mod columns;
pub mod summary;
