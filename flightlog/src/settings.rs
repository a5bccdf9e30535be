//! The estimator settings as the front ends take them (the `am` command's
//! flags, the Python package's keywords): the checks and the messages,
//! each naming the setting as its caller spells it.

use estimator::nalgebra::SVector;

/// A finite, positive number.
pub fn positive(name: &str, value: f64) -> Result<f64, String> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(format!("{name}: must be finite and positive, got {value}"))
    }
}

/// A finite number, zero or more.
pub fn nonnegative(name: &str, value: f64) -> Result<f64, String> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(format!("{name}: must be finite and zero or more, got {value}"))
    }
}

/// One value for every speed, or one per speed (named `speeds`), each
/// finite and positive.
pub fn per_speed<const NV: usize>(name: &str, values: &[f64], speeds: &[&str]) -> Result<SVector<f64, NV>, String> {
    let v: SVector<f64, NV> = match values.len() {
        1 => SVector::repeat(values[0]),
        n if n == NV => SVector::from_column_slice(values),
        n => return Err(format!("{name}: {n} values given; give one, or one per speed ({})", speeds.join(", "))),
    };
    if let Some(bad) = v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
        return Err(format!("{name}: every value must be finite and positive, got {bad}"));
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    //! Catches: a per-speed setting of the wrong length accepted, or a
    //! zero or NaN deviation let through to the filter.
    use super::*;

    #[test]
    fn one_value_or_one_per_speed_each_positive() {
        assert_eq!(per_speed::<3>("s", &[2.0], &["a", "b", "c"]).unwrap(), SVector::<f64, 3>::repeat(2.0));
        assert!(per_speed::<3>("--s", &[1.0, 2.0], &["a", "b", "c"]).unwrap_err().contains("--s: 2 values"));
        assert!(per_speed::<2>("s", &[1.0, f64::NAN], &["a", "b"]).unwrap_err().contains("finite and positive"));
        assert!(positive("r", 0.0).is_err() && positive("r", 0.5) == Ok(0.5));
    }
}
