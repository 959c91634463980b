//! The paper's claims, tested. Each claim ([`catalogue`]) is quoted verbatim and decided by
//! tests stated before any run, in a closed vocabulary ([`criterion`]); `laservs claims`
//! ([`run`]) runs the campaigns they read, measures each test ([`evidence`]) and writes
//! `claims.json` and its page ([`page`]). [`reads`] measures which beliefs each law reads, for
//! any rig.

pub mod catalogue;
pub mod criterion;
pub mod evidence;
pub mod operations;
pub mod page;
pub mod reads;
pub mod report;
pub mod run;
