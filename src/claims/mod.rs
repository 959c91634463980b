//! The paper's claims, measured. For now: which beliefs each law reads ([`reads`]), the
//! deterministic evidence of claims 2, 3 and 5 (issue 17 builds the claims report on it).

pub mod reads;
