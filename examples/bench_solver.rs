//! Times sparse Cholesky factor + solve of 2D grid Laplacians (~50K and
//! ~200K unknowns, Dirichlet boundary) and the shift-invert eigensolver.
//!
//! Run with `cargo run --release --example bench_solver`.

use std::time::Instant;
use topchart::field::eigen::{EigenOptions, smallest_generalized_eigenpairs};
use topchart::field::solver::{Cholesky, DirichletSolver, Precision, SolverError, SymmetricMatrix};

fn grid_laplacian(nx: usize, ny: usize) -> Result<SymmetricMatrix, SolverError> {
    let mut e = Vec::with_capacity(2 * nx * ny);
    for y in 0..ny {
        for x in 0..nx {
            let i = y * nx + x;
            if x + 1 < nx {
                e.push((i, i + 1, 1.0));
            }
            if y + 1 < ny {
                e.push((i, i + nx, 1.0));
            }
        }
    }
    SymmetricMatrix::from_laplacian_edges(nx * ny, &e)
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn main() -> Result<(), SolverError> {
    // Double versus mixed precision on one grid (same matrix, same right-hand side).
    for side in [448usize, 896] {
        let n = side * side;
        let a = grid_laplacian(side, side)?.add_diagonal(&vec![1e-6; n])?;
        let rhs: Vec<f64> = (0..n).map(|i| (i % 7) as f64 - 3.0).collect();
        let mut xs = Vec::new();
        for p in [Precision::Double, Precision::Mixed] {
            let t = Instant::now();
            let chol = Cholesky::factor_with(a.clone(), p)?;
            let t_factor = ms(t);
            let t = Instant::now();
            xs.push(chol.solve(&rhs)?);
            println!(
                "n = {n:>7} {p:?}: factor {t_factor:8.1} ms | solve {:7.1} ms",
                ms(t)
            );
        }
        let d = xs[0]
            .iter()
            .zip(&xs[1])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let s = xs[0].iter().map(|a| a.abs()).fold(0.0, f64::max);
        println!("  max difference {:.1e} of max |x| {s:.1e}", d);
    }
    for side in [224usize, 448] {
        let n = side * side;
        let l = grid_laplacian(side, side)?;
        // Screened Laplacian L + 1e-3 I: plain SPD factor/solve.
        let a = l.add_diagonal(&vec![1e-3; n])?;
        let t = Instant::now();
        let chol = Cholesky::factor(&a)?;
        let t_factor = ms(t);
        let rhs: Vec<f64> = (0..n).map(|i| (i % 7) as f64 - 3.0).collect();
        let t = Instant::now();
        let x = chol.solve(&rhs)?;
        let t_solve = ms(t);
        let mut many: Vec<f64> = (0..8).flat_map(|_| rhs.iter().copied()).collect();
        let t = Instant::now();
        chol.solve_many_in_place(&mut many, 8)?;
        let t_solve8 = ms(t);
        let r = a.mul_vec(&x)?;
        let res = r
            .iter()
            .zip(&rhs)
            .map(|(u, v)| (u - v).abs())
            .fold(0.0, f64::max);
        println!(
            "n = {n:>6}: factor {t_factor:7.1} ms | solve {t_solve:6.1} ms | 8 rhs {t_solve8:6.1} ms | max residual {res:.1e}"
        );
        // Dirichlet: boundary of the square constrained.
        let boundary: Vec<usize> = (0..n)
            .filter(|&i| {
                i % side == 0 || i % side == side - 1 || i / side == 0 || i / side == side - 1
            })
            .collect();
        let vals: Vec<f64> = boundary.iter().map(|&i| (i % side) as f64).collect();
        let t = Instant::now();
        let d = DirichletSolver::new(&l, &boundary)?;
        let t_new = ms(t);
        let t = Instant::now();
        let _ = d.solve(&vals, None)?;
        println!(
            "           Dirichlet: setup+factor {t_new:7.1} ms | solve {:6.1} ms",
            ms(t)
        );
    }
    let side = 224;
    let n = side * side;
    let l = grid_laplacian(side, side)?;
    let mass = vec![1.0; n];
    for k in [3usize, 4] {
        let t = Instant::now();
        let pairs = smallest_generalized_eigenpairs(&l, &mass, k, &EigenOptions::default())?;
        let lams: Vec<String> = pairs.iter().map(|(l, _)| format!("{l:.6e}")).collect();
        println!(
            "eigen n = {n}, k = {k}: {:7.1} ms, λ = [{}]",
            ms(t),
            lams.join(", ")
        );
    }
    Ok(())
}
