//! The model's rotor layout against a PX4 log's control-allocation
//! parameters. `CA_ROTOR{i}_*` describes the same i-th rotor as the
//! geometry file's i-th `[[rotors]]` (the one `actuator_motors.control[i]`
//! drives). PX4 may normalise arm lengths, so only directions are
//! compared: the rotor's bearing in the body's x-y plane, its thrust axis,
//! its full thrust (`CA_ROTOR{i}_CT`, PX4's thrust per unit of normalised
//! command, against the rotor's `thrust_scale`) and its spin (a geometry file's `spin` is −sign(`CA_ROTOR{i}_KM`): PX4's
//! KM is the yaw moment about FRD's down axis, the project's spin about
//! FLU's up axis).

use estimator::structure::Structure;
use estimator::{GeneratedModel, Model, Parameters};

use super::frames::frd_to_flu;
use super::LogIndex;

/// Bearings and axes further apart than this [deg] are a mismatch.
pub const ANGLE_TOLERANCE_DEG: f64 = 5.0;
/// A thrust scale further than this fraction from `CA_ROTOR{i}_CT` is named.
pub const THRUST_TOLERANCE: f64 = 0.2;

fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    let dot: f64 = (0..3).map(|k| a[k] * b[k]).sum();
    let na = (0..3).map(|k| a[k] * a[k]).sum::<f64>().sqrt();
    let nb = (0..3).map(|k| b[k] * b[k]).sum::<f64>().sqrt();
    (dot / (na * nb)).clamp(-1.0, 1.0).acos().to_degrees()
}

/// Warnings, one per mismatch, naming the rotor and the parameter; none
/// when the log has no `CA_ROTOR*` parameters.
pub fn check<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    model: &Model<G, NQ, NV, NU, NF>,
    index: &LogIndex,
) -> Vec<String> {
    let p = &index.parameters;
    let Some(&count) = p.get("CA_ROTOR_COUNT") else { return Vec::new() };
    let s: &Structure = G::STRUCTURE;
    let params = model.params().as_slice();
    let mut w = Vec::new();
    let count = count as usize;
    if count != s.rotors.len() {
        w.push(format!(
            "the log's CA_ROTOR_COUNT is {count}, {} has {} rotors: actuator_motors.control[i] may not drive the rotor you think",
            G::NAME,
            s.rotors.len()
        ));
    }
    for (i, rotor) in s.rotors.iter().enumerate().take(count) {
        let name = G::INPUTS[rotor.input].name;
        let get = |k: &str| p.get(&format!("CA_ROTOR{i}_{k}")).copied();
        if let (Some(px), Some(py)) = (get("PX"), get("PY")) {
            let theirs = frd_to_flu([px, py, 0.0]);
            let ours = Structure::vector(params, &rotor.position);
            let ours = [ours[0], ours[1], 0.0];
            let a = angle_deg(theirs, ours);
            if a > ANGLE_TOLERANCE_DEG {
                w.push(format!(
                    "rotor {i} ({name}): CA_ROTOR{i}_PX/PY put it at a bearing {a:.0} degrees from the geometry file's \
                     (PX4 FRD ({px}, {py}) is FLU ({:.3}, {:.3}); the model has ({:.3}, {:.3})): check the rotor order",
                    theirs[0], theirs[1], ours[0], ours[1]
                ));
            }
        }
        let axis = [get("AX").unwrap_or(0.0), get("AY").unwrap_or(0.0), get("AZ").unwrap_or(-1.0)];
        // CA_ROTOR{i}_A* is the thrust direction... as PX4 defines it, "up" is (0, 0, -1) in FRD.
        let theirs = frd_to_flu(axis);
        let a = angle_deg(theirs, rotor.axis);
        if a > ANGLE_TOLERANCE_DEG {
            w.push(format!(
                "rotor {i} ({name}): CA_ROTOR{i}_AX/AY/AZ is {a:.0} degrees from the geometry file's axis {:?}",
                rotor.axis
            ));
        }
        // actuator_motors is normalised: a rotor's thrust_scale is its full
        // thrust [N], which PX4's allocation calls CA_ROTOR{i}_CT.
        let scale = params[rotor.thrust_scale];
        if let Some(ct) = get("CT").filter(|ct| *ct > 0.0) {
            if (scale - ct).abs() > THRUST_TOLERANCE * ct {
                w.push(format!(
                    "rotor {i} ({name}): {name}_thrust_scale is {scale}, the log's CA_ROTOR{i}_CT is {ct} N: \
                     actuator_motors.control is normalised, so thrust_scale should be the rotor's full thrust \
                     (--param {name}_thrust_scale=...)"
                ));
            }
        }
        if let Some(km) = get("KM") {
            if km != 0.0 && rotor.reaction.is_some() && -km.signum() != rotor.spin {
                w.push(format!(
                    "rotor {i} ({name}): CA_ROTOR{i}_KM = {km} spins it the other way from the geometry file's \
                     spin = {} (spin = -sign(KM))",
                    rotor.spin
                ));
            }
        }
    }
    w
}

#[cfg(test)]
mod tests {
    //! The reference is PX4's own generic quadrotor-X airframe: its
    //! published control-allocation defaults (motor 1 front right and
    //! motor 2 rear left counter-clockwise, KM = +0.05; motors 3 and 4
    //! clockwise, KM = -0.05; arms at (+-0.15, +-0.15) m in FRD). The
    //! `tool` model numbers its rotors as PX4 does.
    //!
    //! Fails on: a position compared without the FRD -> FLU flip (every
    //! rotor would mismatch), the spin compared with the wrong sign of KM,
    //! a mismatch that names the wrong rotor.
    use super::*;
    use estimator::tool::{Model, Tool};

    fn quad_x() -> LogIndex {
        let mut index = LogIndex::default();
        let p = &mut index.parameters;
        p.insert("CA_ROTOR_COUNT".into(), 4.0);
        for (i, (px, py, km)) in [(0.15, 0.15, 0.05), (-0.15, -0.15, 0.05), (0.15, -0.15, -0.05), (-0.15, 0.15, -0.05)]
            .into_iter()
            .enumerate()
        {
            p.insert(format!("CA_ROTOR{i}_PX"), px);
            p.insert(format!("CA_ROTOR{i}_PY"), py);
            p.insert(format!("CA_ROTOR{i}_KM"), km);
        }
        index
    }

    #[test]
    fn px4s_quad_x_matches_the_tool_model_and_a_swap_is_named() {
        let model = Model::with_defaults();
        assert_eq!(check::<Tool, 7, 6, 4, 3>(&model, &quad_x()), Vec::<String>::new());
        // Motors 1 and 3 swapped in the airframe (a wiring mistake).
        let mut swapped = quad_x();
        let p = &mut swapped.parameters;
        for key in ["PX", "PY", "KM"] {
            let (a, b) = (p[&format!("CA_ROTOR0_{key}")], p[&format!("CA_ROTOR2_{key}")]);
            p.insert(format!("CA_ROTOR0_{key}"), b);
            p.insert(format!("CA_ROTOR2_{key}"), a);
        }
        let w = check::<Tool, 7, 6, 4, 3>(&model, &swapped);
        assert_eq!(w.len(), 4, "{w:#?}");
        assert!(w[0].starts_with("rotor 0 (m1): CA_ROTOR0_PX/PY") && w[0].contains("90 degrees"), "{}", w[0]);
        assert!(w[1].starts_with("rotor 0 (m1): CA_ROTOR0_KM = -0.05"), "{}", w[1]);
        assert!(w[2].starts_with("rotor 2 (m3)") && w[3].starts_with("rotor 2 (m3)"));
        // PX4's default thrust coefficient, 6.5 N per unit command, against
        // the tool's thrust_scale of 1 (a geometry file in newtons).
        let mut ct = quad_x();
        for i in 0..4 {
            ct.parameters.insert(format!("CA_ROTOR{i}_CT"), 6.5);
        }
        let w = check::<Tool, 7, 6, 4, 3>(&model, &ct);
        assert_eq!(w.len(), 4, "{w:#?}");
        assert!(w[3].starts_with("rotor 3 (m4): m4_thrust_scale is 1, the log's CA_ROTOR3_CT is 6.5 N"), "{}", w[3]);
        // A log without the parameters checks nothing.
        assert!(check::<Tool, 7, 6, 4, 3>(&model, &LogIndex::default()).is_empty());
    }
}
