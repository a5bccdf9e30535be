//! `am verify`: every generated term against independent numerics and the
//! Newton-Euler oracle (`modelcheck`), printed as a table per model.

use estimator::GeneratedModel;

/// Checks model `G` on `samples` random states from `seed` and prints the
/// table; whether every check passed.
pub fn verify_model<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    samples: usize,
    seed: u64,
) -> Result<bool, String> {
    let checks =
        modelcheck::checks::verify::<G, NQ, NV, NU, NF>(samples, seed).map_err(|e| format!("{}: {e}", G::NAME))?;
    print!("{}", modelcheck::checks::table(G::NAME, samples, seed, &checks));
    let failed: Vec<_> = checks.iter().filter(|c| !c.passed).collect();
    if failed.is_empty() {
        println!("all {} checks passed\n", checks.len());
    } else {
        println!("{} of {} checks FAILED\n", failed.len(), checks.len());
    }
    Ok(failed.is_empty())
}
