//! The oracle: without steps it is its start filter, and fitting lowers
//! the loss it fits.

use matmip::brdf::BrdfModel;
use matmip::material::procedural::{generate, Pattern};
use matmip::mip::{pyramid_cpu, Filter};
use matmip_trainer::loss::Objective;
use matmip_trainer::oracle::{oracle_levels, OracleOptions};

fn options(steps: usize) -> OracleOptions {
    OracleOptions {
        objective: Objective {
            brdf: BrdfModel::Ggx,
            l1: 0.3,
            perceptual: 0.0,
            flip: 3.0,
            mse: 0.0,
            relative_to_box: 0.0,
        },
        start: Filter::SggxWeighted,
        steps,
        pairs: 4,
        batches: 2,
        protocol_configs: false,
        learning_rate: 3e-3,
        seed: 7,
    }
}

#[test]
fn without_steps_the_oracle_is_its_start_filter() {
    let m = generate(Pattern::Rock, 64, 64, 3);
    let fitted = oracle_levels(&options(0), &m, &mut |_, _| {});
    let start = pyramid_cpu(Filter::SggxWeighted, &m);
    assert_eq!(fitted.len(), 6);
    for k in 1..=5 {
        for (f, s) in fitted[k].normal.iter().zip(&start[k].normal) {
            assert!(
                (0..3).all(|c| (f[c] - s[c]).abs() < 2e-3),
                "level {k}: {f:?} {s:?}"
            );
        }
        for (f, s) in fitted[k].roughness.iter().zip(&start[k].roughness) {
            let d = (f.a - s.a)
                .abs()
                .max((f.b - s.b).abs())
                .max((f.c - s.c).abs());
            assert!(d < 1e-5, "level {k}: {f:?} {s:?}");
        }
        assert_eq!(
            fitted[k].base_color, start[k].base_color,
            "level {k}: color is box filtered"
        );
    }
}

#[test]
fn fitting_lowers_the_loss() {
    let m = generate(Pattern::Gravel, 32, 32, 5);
    let mut losses = vec![];
    oracle_levels(&options(12), &m, &mut |_, loss| losses.push(loss));
    assert_eq!(losses.len(), 12);
    // Steps cycle through two batches of ground truth: compare like with like.
    assert!(
        losses[10] < losses[0] && losses[11] < losses[1],
        "{losses:?}"
    );
}

#[test]
fn fitting_under_the_protocol_configurations_lowers_the_loss() {
    let m = generate(Pattern::Pebbles, 32, 32, 6);
    let mut losses = vec![];
    let options = OracleOptions {
        protocol_configs: true,
        ..options(6)
    };
    oracle_levels(&options, &m, &mut |_, loss| losses.push(loss));
    assert!(losses[5] < losses[0], "{losses:?}");
}
