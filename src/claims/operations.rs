//! How much arithmetic each law's function does, counted in the compiled program (the paper's
//! "the more geometry is used, the simpler the control gets"): the WGSL is parsed by naga, and
//! a function's count is its arithmetic expressions (binary and unary operators, built-in math
//! functions such as `cross`, `dot`, `length`, and `select`), each counted once however wide its
//! vectors, plus the full count of every function it calls, once per call site (as inlined).
//! Static counts: a branch counts whether taken or not.

use crate::model::Law;
use naga::{Block, Expression, Function, Handle, Module, Statement};
use std::collections::HashMap;

/// The WGSL function of each law (shaders/laws.wgsl; `law_omega` dispatches to them).
pub fn function_of(law: Law) -> &'static str {
    match law {
        Law::Standard => "standard",
        Law::Alternate => "alternate",
        Law::Epipolar => "epipolar",
        Law::EpipolarPrinted => "epipolar_printed",
        Law::Trifocal | Law::TrifocalPrinted => "trifocal",
        Law::StandardDesired => "standard_desired",
        Law::StandardMean => "standard_mean",
    }
}

/// Arithmetic operations of each named function of `module`, its callees included.
pub fn counts(module: &Module) -> HashMap<String, u64> {
    let mut memo: HashMap<Handle<Function>, u64> = HashMap::new();
    let mut out = HashMap::new();
    for (h, f) in module.functions.iter() {
        let n = count(module, h, &mut memo);
        if let Some(name) = &f.name {
            out.insert(name.clone(), n);
        }
    }
    out
}

fn count(module: &Module, h: Handle<Function>, memo: &mut HashMap<Handle<Function>, u64>) -> u64 {
    if let Some(n) = memo.get(&h) {
        return *n;
    }
    let f = &module.functions[h];
    let own = f
        .expressions
        .iter()
        .filter(|(_, e)| {
            matches!(
                e,
                Expression::Binary { .. }
                    | Expression::Unary { .. }
                    | Expression::Math { .. }
                    | Expression::Select { .. }
            )
        })
        .count() as u64;
    let mut calls = Vec::new();
    callees(&f.body, &mut calls);
    let n = own + calls.iter().map(|c| count(module, *c, memo)).sum::<u64>();
    memo.insert(h, n);
    n
}

fn callees(block: &Block, out: &mut Vec<Handle<Function>>) {
    for s in block.iter() {
        match s {
            Statement::Call { function, .. } => out.push(*function),
            Statement::Block(b) => callees(b, out),
            Statement::If { accept, reject, .. } => {
                callees(accept, out);
                callees(reject, out);
            }
            Statement::Loop {
                body, continuing, ..
            } => {
                callees(body, out);
                callees(continuing, out);
            }
            Statement::Switch { cases, .. } => {
                for c in cases {
                    callees(&c.body, out);
                }
            }
            _ => {}
        }
    }
}

/// The shipped program's count for each law.
pub fn of_laws() -> HashMap<Law, u64> {
    let source = crate::gpu::shader::source(crate::gpu::shader::Integers::Int32);
    let module = naga::front::wgsl::parse_str(&source).expect("the shipped program parses");
    let counts = counts(&module);
    Law::ALL
        .iter()
        .map(|&l| (l, counts[function_of(l)]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_by_hand() {
        // a: x * 2 + 1 is two operations; b calls a twice and multiplies: 2 + 2 + 1; c has a
        // branch with a `select` and a `cross` (counted whether taken or not) and calls b once.
        let module = naga::front::wgsl::parse_str(
            "fn a(x: f32) -> f32 { return x * 2.0 + 1.0; }
             fn b(x: f32) -> f32 { return a(x) * a(x); }
             fn c(x: f32, v: vec3<f32>) -> f32 {
                 var y = b(x);
                 if (x > 0.0) { y = select(y, 1.0, y > 2.0) + cross(v, v).x; }
                 return -y;
             }",
        )
        .unwrap();
        let n = counts(&module);
        assert_eq!(n["a"], 2);
        assert_eq!(n["b"], 5);
        // c: `x > 0.0`, `select`, `y > 2.0`, `+`, `cross`, unary `-` = 6, plus b's 5.
        assert_eq!(n["c"], 11);
    }

    #[test]
    fn every_law_has_a_function_in_the_program() {
        let n = of_laws();
        assert_eq!(n.len(), Law::ALL.len());
        assert!(n.values().all(|&c| c > 0));
    }
}
