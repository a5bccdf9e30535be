//! The primitive kinematics a model emits besides its dynamic terms: body
//! poses and inertias, rotor positions and axes, tendon lengths. Checks
//! rebuild energies and generalised forces from these, independently of the
//! symbolic derivation.

use estimator::nalgebra::{DMatrix, DVector, SVector};
use estimator::spec::FunctionId;
use estimator::{Error, GeneratedModel, Model, Parameters, Workspace};

/// Every rigid body of the model at one configuration.
#[derive(Clone, Debug)]
pub struct Bodies {
    /// Mass of each body [kg].
    pub mass: Vec<f64>,
    /// Centre of mass, world frame (dim space).
    pub com: Vec<DVector<f64>>,
    /// Body-to-world rotation (space x space).
    pub rotation: Vec<DMatrix<f64>>,
    /// Rotational inertia about the COM in the body frame (1 x 1 planar, 3 x 3 spatial).
    pub inertia: Vec<DMatrix<f64>>,
}

/// Actuator geometry at one configuration.
#[derive(Clone, Debug)]
pub struct Actuators {
    /// Each rotor's position, world frame [m].
    pub rotor_position: Vec<DVector<f64>>,
    /// Each rotor's unit thrust axis, world frame.
    pub rotor_axis: Vec<DVector<f64>>,
    /// Each tendon's length along its routing [m].
    pub tendon_length: Vec<f64>,
}

fn columns(data: &[f64], rows: usize) -> Vec<DVector<f64>> {
    data.chunks(rows).map(DVector::from_column_slice).collect()
}

fn squares(data: &[f64], count: usize) -> Vec<DMatrix<f64>> {
    if count == 0 {
        return Vec::new();
    }
    let n = ((data.len() / count) as f64).sqrt().round() as usize;
    data.chunks(n * n).map(|c| DMatrix::from_column_slice(n, n, c)).collect()
}

/// Every body of model `G` at configuration q, from the generated `bodies` function.
pub fn bodies<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    model: &Model<G, NQ, NV, NU, NF>,
    ws: &mut Workspace<G, NQ, NV, NU, NF>,
    q: &SVector<f64, NQ>,
) -> Result<Bodies, Error> {
    let sizes = G::function(FunctionId::Bodies).output_sizes;
    let mut out: Vec<Vec<f64>> = sizes.iter().map(|&n| vec![0.0; n]).collect();
    let [m, c, r, i] = &mut out[..] else { unreachable!("bodies has four outputs (checked against spec.rs)") };
    ws.call(FunctionId::Bodies, [q.as_slice(), model.params().as_slice()], [m, c, r, i])?;
    let count = out[0].len();
    let space = out[1].len() / count;
    Ok(Bodies {
        mass: out[0].clone(),
        com: columns(&out[1], space),
        rotation: squares(&out[2], count),
        inertia: squares(&out[3], count),
    })
}

/// The actuator geometry of model `G` at configuration q, from the generated `actuators` function.
pub fn actuators<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    ws: &mut Workspace<G, NQ, NV, NU, NF>,
    q: &SVector<f64, NQ>,
) -> Result<Actuators, Error> {
    let sizes = G::function(FunctionId::Actuators).output_sizes;
    let mut out: Vec<Vec<f64>> = sizes.iter().map(|&n| vec![0.0; n]).collect();
    let [pos, axis, len] = &mut out[..] else { unreachable!("actuators has three outputs (checked against spec.rs)") };
    ws.call(FunctionId::Actuators, [q.as_slice(), model.params().as_slice()], [pos, axis, len])?;
    let rotors = G::INPUTS.iter().filter(|i| i.kind == estimator::InputKind::Thrust).count();
    let space = out[0].len().checked_div(rotors).unwrap_or(0);
    Ok(Actuators {
        rotor_position: columns(&out[0], space.max(1)),
        rotor_axis: columns(&out[1], space.max(1)),
        tendon_length: out[2].clone(),
    })
}

/// Angular velocity in the body frame from a rotation and its time
/// derivative: vee(R^T Rdot), a scalar in the plane.
pub fn body_angular_velocity(rotation: &DMatrix<f64>, rotation_rate: &DMatrix<f64>) -> DVector<f64> {
    let w = rotation.transpose() * rotation_rate;
    match w.nrows() {
        2 => DVector::from_element(1, w[(1, 0)]),
        3 => DVector::from_column_slice(&[w[(2, 1)], w[(0, 2)], w[(1, 0)]]),
        n => panic!("rotations of dimension {n} are not supported"),
    }
}
