//! The matrix exponential by scaling and squaring with Padé approximants of degree 3, 5, 9 or 13
//! (Higham 2005, the algorithm of SciPy's and MATLAB's `expm`).
//!
//! Bounded: the number of squarings is ceil(log2(||A||_1 / theta_13)), at most about 1030 for a
//! finite A; the caller's cancellation check is polled between squarings. An exponential that
//! overflows is an error, not a matrix of infinities.

use nalgebra::DMatrix;

use crate::error::{poll, Cancel, LqgError, Result};
use crate::linalg::norm1;

/// Largest ||A||_1 for which the Padé approximant of each degree is accurate to double precision.
const THETA: [(usize, f64); 4] = [
    (3, 1.495585217958292e-2),
    (5, 2.53939833006323e-1),
    (9, 9.504178996162932e-1),
    (13, 5.371920351148152),
];

const B3: [f64; 4] = [120.0, 60.0, 12.0, 1.0];
const B5: [f64; 6] = [30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0];
const B9: [f64; 10] = [
    17643225600.0,
    8821612800.0,
    2075673600.0,
    302702400.0,
    30270240.0,
    2162160.0,
    110880.0,
    3960.0,
    90.0,
    1.0,
];
const B13: [f64; 14] = [
    64764752532480000.0,
    32382376266240000.0,
    7771770303897600.0,
    1187353796428800.0,
    129060195264000.0,
    10559470521600.0,
    670442572800.0,
    33522128640.0,
    1323241920.0,
    40840800.0,
    960960.0,
    16380.0,
    182.0,
    1.0,
];

/// U and V of a low-degree approximant: U = A sum b_odd A^(k-1), V = sum b_even A^k.
fn low_degree(a: &DMatrix<f64>, b: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let a2 = a * a;
    let mut power = DMatrix::identity(n, n);
    let mut u = DMatrix::zeros(n, n);
    let mut v = DMatrix::zeros(n, n);
    for pair in b.chunks(2) {
        v += &power * pair[0];
        u += &power * pair[1];
        power = &power * &a2;
    }
    (a * u, v)
}

fn degree_13(a: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let b = &B13;
    let identity = DMatrix::<f64>::identity(n, n);
    let a2 = a * a;
    let a4 = &a2 * &a2;
    let a6 = &a4 * &a2;
    let inner_u = &a6 * b[13] + &a4 * b[11] + &a2 * b[9];
    let u = a * (&a6 * inner_u + &a6 * b[7] + &a4 * b[5] + &a2 * b[3] + &identity * b[1]);
    let inner_v = &a6 * b[12] + &a4 * b[10] + &a2 * b[8];
    let v = &a6 * inner_v + &a6 * b[6] + &a4 * b[4] + &a2 * b[2] + identity * b[0];
    (u, v)
}

fn overflow(detail: String) -> LqgError {
    LqgError::Overflow {
        what: "the matrix exponential",
        detail,
    }
}

/// e^A, or an error when it overflows or `cancel` (polled before the Padé step and between
/// squarings) asks to stop.
pub fn expm(a: &DMatrix<f64>, cancel: Cancel) -> Result<DMatrix<f64>> {
    let norm = norm1(a);
    if !norm.is_finite() {
        return Err(overflow(format!("the argument's norm is {norm:e}")));
    }
    let (u, v, squarings) = match THETA.iter().find(|(_, theta)| norm <= *theta) {
        Some((3, _)) => {
            let (u, v) = low_degree(a, &B3);
            (u, v, 0)
        }
        Some((5, _)) => {
            let (u, v) = low_degree(a, &B5);
            (u, v, 0)
        }
        Some((9, _)) => {
            let (u, v) = low_degree(a, &B9);
            (u, v, 0)
        }
        _ => {
            // At most 1030 for a finite norm (2^1024 / 5.37).
            let squarings = (norm / THETA[3].1).log2().ceil().max(0.0) as i32;
            let scaled = a * 2f64.powi(-squarings);
            let (u, v) = degree_13(&scaled);
            (u, v, squarings)
        }
    };
    poll(cancel)?;
    let Some(mut e) = (&v - &u).lu().solve(&(&v + &u)) else {
        return Err(overflow("the Padé denominator is singular".into()));
    };
    for step in 0..squarings {
        if !e.iter().all(|x| x.is_finite()) {
            return Err(overflow(format!(
                "an entry exceeds the floating-point range after {step} of {squarings} squarings"
            )));
        }
        poll(cancel)?;
        e = &e * &e;
    }
    if !e.iter().all(|x| x.is_finite()) {
        return Err(overflow(format!(
            "an entry exceeds the floating-point range (||A||_1 = {norm:e})"
        )));
    }
    Ok(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_exponentials_match_exp() {
        for x in [
            -700.0, -30.0, -1.0, -1e-3, 0.0, 1e-8, 0.1, 0.5, 2.0, 7.0, 50.0, 700.0,
        ] {
            let e = expm(&DMatrix::from_element(1, 1, x), crate::error::NEVER).unwrap();
            let expected: f64 = f64::exp(x);
            assert!((e[(0, 0)] - expected).abs() <= 1e-13 * expected, "{x}");
        }
    }

    #[test]
    fn overflow_is_an_error_and_squaring_is_bounded() {
        assert!(matches!(
            expm(&DMatrix::from_element(1, 1, 1000.0), crate::error::NEVER),
            Err(LqgError::Overflow { .. })
        ));
        let tiny = expm(&DMatrix::from_element(1, 1, -1e300), crate::error::NEVER).unwrap();
        assert_eq!(tiny[(0, 0)], 0.0);
        let polls = std::cell::Cell::new(0);
        let stopped = expm(&DMatrix::from_element(1, 1, -1e300), &|| {
            polls.set(polls.get() + 1);
            polls.get() > 3
        });
        assert!(matches!(stopped, Err(LqgError::Interrupted)));
    }
}
