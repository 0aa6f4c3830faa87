use nalgebra::DMatrix;
fn load(name: &str) -> DMatrix<f64> {
    let text = std::fs::read_to_string(format!("/tmp/c1662_{name}.txt")).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}
fn main() {
    let (a, b, q, r) = (load("A"), load("B"), load("Q"), load("R"));
    let s = lqg_core::solve_care(&a, &b, &q, &r, None, None, &Default::default());
    println!("{s:?}");
}
