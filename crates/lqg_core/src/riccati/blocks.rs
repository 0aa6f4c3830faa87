//! Decoupled problems split into independent blocks.
//!
//! When the states and inputs fall into groups that no entry of A, B, Q, R, S or E connects
//! (the paper's three joints, for instance), the Riccati solution is block diagonal and each
//! block is a smaller Riccati equation. Solving the blocks separately is faster (cubic cost per
//! block) and exact in its zeros: a dense solver leaves rounding-level coupling between joints
//! that are physically independent.

use nalgebra::DMatrix;

use super::residual::ResidualTerms;
use super::solve::DenseSolver;
use super::{
    relative_residual, small, Problem, RiccatiSolution, Roles, SolveInfo, SolveOptions, Time,
};
use crate::error::{Cancel, Result};

pub(crate) struct Block {
    states: Vec<usize>,
    inputs: Vec<usize>,
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

fn union(parent: &mut [usize], i: usize, j: usize) {
    let (ri, rj) = (find(parent, i), find(parent, j));
    if ri != rj {
        parent[ri.max(rj)] = ri.min(rj);
    }
}

/// The blocks of a decoupled problem; `None` when there is a single block, or when some block
/// has no input (that block is a Lyapunov equation, left to the dense solver's diagnostics).
pub(crate) fn decoupled(p: &Problem) -> Option<Vec<Block>> {
    let n = p.a.nrows();
    let m = p.b.ncols();
    if n + m <= 2 {
        return None;
    }
    // Nodes 0..n are states, n..n+m inputs.
    let mut parent: Vec<usize> = (0..n + m).collect();
    for i in 0..n {
        for j in 0..n {
            let e = p.e.is_some_and(|e| e[(i, j)] != 0.0);
            if p.a[(i, j)] != 0.0 || p.q[(i, j)] != 0.0 || e {
                union(&mut parent, i, j);
            }
        }
        for k in 0..m {
            if p.b[(i, k)] != 0.0 || p.s.is_some_and(|s| s[(i, k)] != 0.0) {
                union(&mut parent, i, n + k);
            }
        }
    }
    for k in 0..m {
        for l in 0..m {
            if p.r[(k, l)] != 0.0 {
                union(&mut parent, n + k, n + l);
            }
        }
    }
    let mut roots: Vec<usize> = Vec::with_capacity(n);
    let mut blocks: Vec<Block> = Vec::with_capacity(n);
    for node in 0..n + m {
        let root = find(&mut parent, node);
        let index = match roots.iter().position(|&r| r == root) {
            Some(index) => index,
            None => {
                roots.push(root);
                blocks.push(Block {
                    states: Vec::with_capacity(n),
                    inputs: Vec::with_capacity(m),
                });
                blocks.len() - 1
            }
        };
        if node < n {
            blocks[index].states.push(node);
        } else {
            blocks[index].inputs.push(node - n);
        }
    }
    let usable = blocks.len() > 1
        && blocks
            .iter()
            .all(|b| !b.states.is_empty() && !b.inputs.is_empty());
    usable.then_some(blocks)
}

fn select(m: &DMatrix<f64>, rows: &[usize], cols: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), cols.len(), |i, j| m[(rows[i], cols[j])])
}

/// Solve each block with `dense` and assemble the block-diagonal solution.
pub(crate) fn solve(
    time: Time,
    p: &Problem,
    roles: &Roles,
    options: &SolveOptions,
    blocks: &[Block],
    dense: DenseSolver,
    cancel: Cancel,
) -> Result<RiccatiSolution> {
    let n = p.a.nrows();
    let m = p.b.ncols();
    let mut x = DMatrix::zeros(n, n);
    let mut gain = DMatrix::zeros(m, n);
    let mut eigenvalues = Vec::with_capacity(n);
    let mut iterations = 0;
    let mut refinement_steps = 0;
    let mut condition: Option<f64> = None;
    // The residual's terms while every block is solved on the small path (the residual is
    // block diagonal); with any dense block, the assembled solution's residual is computed.
    let mut residual_terms = Some(ResidualTerms::default());
    for block in blocks {
        let (s, u) = (&block.states, &block.inputs);
        // Blocks of at most two states and inputs: the stack-matrix path; any failure there
        // falls through to the dense solver, whose diagnostics then name the cause.
        if let Some(counts) =
            small::solve(time, p, options, s, u, &mut x, &mut gain, &mut eigenvalues)
        {
            iterations = iterations.max(counts.iterations);
            refinement_steps = refinement_steps.max(counts.refinement_steps);
            if let Some(terms) = &mut residual_terms {
                terms.add(&counts.residual);
            }
            if let Some(c) = counts.condition {
                condition = Some(condition.map_or(c, |worst: f64| worst.max(c)));
            }
            continue;
        }
        residual_terms = None;
        let a = select(p.a, s, s);
        let b = select(p.b, s, u);
        let q = select(p.q, s, s);
        let r = select(p.r, u, u);
        let cross = p.s.map(|m| select(m, s, u));
        let e = p.e.map(|m| select(m, s, s));
        let sub = Problem {
            a: &a,
            b: &b,
            q: &q,
            r: &r,
            s: cross.as_ref(),
            e: e.as_ref(),
        };
        let solution = dense(&sub, roles, options, false, cancel)?;
        for (i, &si) in s.iter().enumerate() {
            for (j, &sj) in s.iter().enumerate() {
                x[(si, sj)] = solution.x[(i, j)];
            }
            for (k, &uk) in u.iter().enumerate() {
                gain[(uk, si)] = solution.gain[(k, i)];
            }
        }
        eigenvalues.extend(solution.closed_loop_eigenvalues);
        iterations = iterations.max(solution.info.iterations);
        refinement_steps = refinement_steps.max(solution.info.refinement_steps);
        if let Some(c) = solution.info.condition_estimate {
            condition = Some(condition.map_or(c, |worst: f64| worst.max(c)));
        }
    }
    Ok(RiccatiSolution {
        info: SolveInfo {
            relative_residual: match residual_terms {
                Some(terms) => terms.relative(),
                None => relative_residual(time, p, &x),
            },
            condition_estimate: condition,
            iterations,
            refinement_steps,
        },
        x,
        gain,
        closed_loop_eigenvalues: eigenvalues,
    })
}
