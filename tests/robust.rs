//! Robust design (issue 24 section 3, docs/optimisation.md "Chance constraints"): a
//! `[dispersion]` in a vehicle problem file, chance constraints in the first-order reliability
//! form with exact gradients (nested dual numbers) against central differences, and bad
//! robust problems refused at load with the file, line and key.

use crate::common::repo;
use karman::optimize::Model;
use karman::study::{Study, StudyModel};
use num_dual::DualSVec64;
use std::path::PathBuf;

/// A fresh temporary folder of this name.
fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("karman-robust-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The minimum-diameter fins example (problems/examples/min-diameter-fins.toml) with its
/// constraints `constraints` and a `[dispersion]` table `dispersion`, written to a fresh
/// folder with its vehicle by absolute path.
fn robust_min_diameter(name: &str, constraints: &str, dispersion: &str) -> PathBuf {
    let text = std::fs::read_to_string(repo("problems/examples/min-diameter-fins.toml")).unwrap();
    let vehicle = repo("problems/vehicles/min-diameter-shape.toml");
    let text = text.replace(
        "vehicle = \"../vehicles/min-diameter-shape.toml\"",
        &format!("vehicle = {:?}", vehicle.display().to_string()),
    );
    let (head, rest) = text.split_once("[constraints]\n").unwrap();
    let (_, tail) = rest.split_once("\n\n").unwrap();
    let text = format!("{head}[constraints]\n{constraints}\n\n{tail}\n{dispersion}");
    let p = temp(name).join("problem.toml");
    std::fs::write(&p, text).unwrap();
    p
}

const DISPERSION: &str = "[dispersion]
thrust_scale = { distribution = \"normal\", sigma = 0.01 }
drag_power_off_scale = { distribution = \"normal\", sigma = 0.033 }
cn_alpha_scale = { distribution = \"normal\", sigma = 0.033 }
cp_offset = { distribution = \"normal\", mean = 0.005, sigma = 0.01 }
dry_mass_offset = { distribution = \"normal\", sigma = 0.3 }
\"fins.thickness\" = { distribution = \"uniform\", lower = -0.0005, upper = 0.0005 }
";

const CHANCE: &str = "static_margin_min = { lower = 1.5, probability = 0.99 }
rail_exit_speed = { lower = 30.0, probability = 0.9 }
\"length / body_diameter\" = { upper = 30.0, name = \"slenderness\" }";

/// The chance constraints' exact gradient (first-order reliability form, mixed second
/// derivatives by nested duals) against central differences of their f64 values, both on the
/// step sizes recorded at the design (the anchor: one fixed discrete map), 1e-5 relative.
#[test]
fn chance_constraint_gradients_match_central_differences() {
    let p = robust_min_diameter("gradient", CHANCE, DISPERSION);
    let model = StudyModel::new(Study::load(&p).unwrap()).unwrap();
    let rb = model.robust().expect("chance constraints");
    assert_eq!(rb.chance.len(), 2);
    let x0 = model.study.design("file").unwrap().to_vec();
    let n = x0.len();
    model.anchor_at(&x0).unwrap();
    let no = model.study.objectives.len();
    let f = |x: &[f64]| Model::responses::<f64>(&model, x, &[]).unwrap();
    let base = f(&x0);
    let xd: Vec<DualSVec64<8>> = x0
        .iter()
        .enumerate()
        .map(|(i, &v)| DualSVec64::<8>::from(v).derivative(i))
        .collect();
    let dual = Model::responses(&model, &xd, &[]).unwrap();
    let stats = model.chance_values(&x0).unwrap();
    let mut worst = 0.0f64;
    for (c, ch) in rb.chance.iter().enumerate() {
        let i = no + ch.constraint;
        let name = &model.study.constraints[ch.constraint].name;
        // the value: mu - k sigma with k = Phi^-1(p)
        let s = &stats[c];
        assert!((base[i] - (s.mean - ch.k * s.sigma)).abs() < 1e-12 * s.mean.abs());
        assert!(s.sigma > 0.0 && (dual[i].re - base[i]).abs() < 1e-9 * base[i].abs());
        let g = dual[i]
            .eps
            .unwrap_generic(nalgebra::Const::<8>, nalgebra::Const::<1>);
        let scale: f64 = (0..n)
            .map(|j| (g[j] * model.study.variables[j].scale).abs())
            .fold(0.0, f64::max);
        for j in 0..n {
            let v = &model.study.variables[j];
            let h = 1e-5 * v.scale;
            let (mut up, mut down) = (x0.clone(), x0.clone());
            up[j] += h;
            down[j] -= h;
            let fd = (f(&up)[i] - f(&down)[i]) / (2.0 * h);
            let e = (g[j] - fd).abs() * v.scale / scale;
            eprintln!(
                "d {name} / d {}: dual {:+.9e}  central {fd:+.9e}  rel {e:.1e}",
                v.name, g[j]
            );
            worst = worst.max(e);
        }
    }
    model.clear_anchor();
    assert!(worst < 1e-5, "worst relative error {worst}");
}
