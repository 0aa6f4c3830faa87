//! The relative residual of the original equation, `||residual||_F / (sum of the Frobenius norms
//! of its terms)`, for the dynamic solvers and the fixed-size fast path alike. The terms are
//! kept as squared norms so that the blocks of a decoupled problem (whose residual is block
//! diagonal) can add theirs up.

use nalgebra::{DMatrix, DefaultAllocator, Dim, OMatrix};

use super::standard::Alloc;
use super::{Problem, Time};
use crate::linalg;
use crate::lu::Factor;

/// Squared Frobenius norms of the residual and of the equation's four terms.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ResidualTerms {
    pub residual: f64,
    pub terms: [f64; 4],
}

impl ResidualTerms {
    const SINGULAR: ResidualTerms = ResidualTerms {
        residual: f64::INFINITY,
        terms: [1.0; 4],
    };

    pub fn add(&mut self, other: &ResidualTerms) {
        self.residual += other.residual;
        for (t, o) in self.terms.iter_mut().zip(other.terms) {
            *t += o;
        }
    }

    pub fn relative(&self) -> f64 {
        let residual = self.residual.sqrt();
        let scale: f64 = self.terms.iter().map(|t| t.sqrt()).sum();
        if scale == 0.0 {
            residual
        } else {
            residual / scale
        }
    }
}

/// The original equation's data in any dimension types (E = I when absent).
pub(crate) struct Equation<'a, D: Dim, K: Dim>
where
    DefaultAllocator: Alloc<D, K>,
{
    pub a: &'a OMatrix<f64, D, D>,
    pub b: &'a OMatrix<f64, D, K>,
    pub q: &'a OMatrix<f64, D, D>,
    pub r: &'a OMatrix<f64, K, K>,
    pub s: Option<&'a OMatrix<f64, D, K>>,
    pub e: Option<&'a OMatrix<f64, D, D>>,
}

/// The residual's terms at X: CARE `A'XE + E'XA - (E'XB + S) R^-1 (B'XE + S') + Q`, DARE
/// `A'XA - E'XE - (A'XB + S)(R + B'XB)^-1 (B'XA + S') + Q`.
pub(crate) fn residual_terms<D: Dim, K: Factor>(
    time: Time,
    p: &Equation<D, K>,
    x: &OMatrix<f64, D, D>,
) -> ResidualTerms
where
    DefaultAllocator: Alloc<D, K>,
{
    // Without a descriptor E = I, and a product with I is exact: it is skipped.
    let (t1, t2, coupling, middle) = match time {
        Time::Continuous => {
            let (xe, coupling) = match p.e {
                Some(e) => (x * e, e.transpose() * x * p.b),
                None => (x.clone(), x * p.b),
            };
            (
                p.a.transpose() * &xe,
                xe.transpose() * p.a,
                coupling,
                p.r.clone(),
            )
        }
        Time::Discrete => (
            p.a.transpose() * x * p.a,
            match p.e {
                Some(e) => e.transpose() * x * e,
                None => x.clone(),
            },
            p.a.transpose() * x * p.b,
            p.r + p.b.transpose() * x * p.b,
        ),
    };
    let coupling = match p.s {
        Some(s) => coupling + s,
        None => coupling,
    };
    let Some(solved) = linalg::solve_symmetric(&middle, &coupling.transpose()) else {
        return ResidualTerms::SINGULAR;
    };
    let t3 = &coupling * solved;
    let residual = match time {
        Time::Continuous => &t1 + &t2 - &t3 + p.q,
        Time::Discrete => &t1 - &t2 - &t3 + p.q,
    };
    ResidualTerms {
        residual: residual.norm_squared(),
        terms: [
            t1.norm_squared(),
            t2.norm_squared(),
            t3.norm_squared(),
            p.q.norm_squared(),
        ],
    }
}

/// The relative residual of the original (dynamic) problem at X.
pub(crate) fn relative_residual(time: Time, p: &Problem, x: &DMatrix<f64>) -> f64 {
    let equation = Equation {
        a: p.a,
        b: p.b,
        q: p.q,
        r: p.r,
        s: p.s,
        e: p.e,
    };
    residual_terms(time, &equation, x).relative()
}
