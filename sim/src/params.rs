//! Parameter values given at run time: `--params FILE` (a TOML table of
//! `name = value`) and `--param name=value` (repeatable, applied after the
//! files), names from the model's manifest. An unknown name is an error
//! that lists the known ones; a value is checked with the rest of the
//! parameters when the model is built.

use std::path::Path;

use estimator::{GeneratedModel, Parameters};

/// Parameter values to apply, in order, each with where it came from.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    values: Vec<(String, f64, String)>,
}

/// The largest parameter file read [bytes].
const MAX_FILE_BYTES: u64 = 1 << 20;

impl Overrides {
    /// Reads every `--params` file, then every `--param name=value`.
    pub fn parse(files: &[impl AsRef<Path>], pairs: &[String]) -> Result<Self, String> {
        let mut values = Vec::new();
        for file in files {
            let file = file.as_ref();
            let origin = file.display().to_string();
            let size = std::fs::metadata(file).map_err(|e| format!("{origin}: cannot read: {e}"))?.len();
            if size > MAX_FILE_BYTES {
                return Err(format!("{origin}: {size} bytes; a parameter file is at most {MAX_FILE_BYTES} bytes"));
            }
            let text = std::fs::read_to_string(file).map_err(|e| format!("{origin}: cannot read: {e}"))?;
            let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
            let table: toml::Table =
                toml::from_str(text).map_err(|e| format!("{origin}: {}", e.to_string().trim_end()))?;
            for (name, value) in table {
                let number = match value {
                    toml::Value::Float(x) => x,
                    toml::Value::Integer(i) => i as f64,
                    other => {
                        return Err(format!("{origin}: {name}: expected a number, got {}", other.type_str()));
                    }
                };
                values.push((name, number, origin.clone()));
            }
        }
        for pair in pairs {
            let origin = format!("--param {pair}");
            let (name, value) =
                pair.split_once('=').ok_or_else(|| format!("{origin}: expected name=value (e.g. base_mass=0.55)"))?;
            let value: f64 =
                value.trim().parse().map_err(|_| format!("{origin}: {:?} is not a number", value.trim()))?;
            values.push((name.trim().to_string(), value, origin));
        }
        Ok(Self { values })
    }

    /// Values given by name (a binding's dict), each message naming `origin`.
    pub fn from_values(values: impl IntoIterator<Item = (String, f64)>, origin: &str) -> Self {
        Self { values: values.into_iter().map(|(name, value)| (name, value, origin.to_string())).collect() }
    }

    /// No values at all.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Sets every value on `params`; the first unknown name is an error.
    pub fn apply<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        &self,
        params: &mut G::Params,
    ) -> Result<(), String> {
        for (name, value, origin) in &self.values {
            params.set(name, *value).map_err(|_| format!("{origin}: {}", unknown::<G, NQ, NV, NU, NF>(name)))?;
        }
        Ok(())
    }

    /// The model's default parameters with these values, validated.
    pub fn model<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        &self,
    ) -> Result<estimator::Model<G, NQ, NV, NU, NF>, String> {
        let mut params = G::Params::default();
        self.apply::<G, NQ, NV, NU, NF>(&mut params)?;
        estimator::Model::new(params).map_err(|e| e.to_string())
    }
}

/// The message for a parameter name the model does not have.
pub fn unknown<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    name: &str,
) -> String {
    let known: Vec<&str> = G::Params::specs().iter().map(|s| s.name).collect();
    format!("unknown parameter {name:?} of {} (known: {})", G::NAME, known.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;
    use estimator::planar4::Planar4;

    #[test]
    fn pairs_and_files_apply_in_order_and_unknown_names_list_the_known_ones() {
        let dir = std::env::temp_dir().join(format!("am-params-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("payload.toml");
        std::fs::write(&file, "link4_mass = 0.02\nbase_mass = 0.6\n").unwrap();
        let o = Overrides::parse(&[&file], &["base_mass=0.7".to_string()]).unwrap();
        let model = o.model::<Planar4, 7, 7, 4, 2>().unwrap();
        assert_eq!(model.params().link4_mass, 0.02);
        assert_eq!(model.params().base_mass, 0.7, "--param wins over the file");
        let err = Overrides::parse(&[] as &[&Path], &["bass_mass=1".to_string()])
            .unwrap()
            .model::<Planar4, 7, 7, 4, 2>()
            .unwrap_err();
        assert!(
            err.starts_with(
                "--param bass_mass=1: unknown parameter \"bass_mass\" of planar4 (known: gravity, base_mass"
            ),
            "{err}"
        );
        assert!(Overrides::parse(&[] as &[&Path], &["base_mass".to_string()]).unwrap_err().contains("name=value"));
        assert!(Overrides::parse(&[] as &[&Path], &["base_mass=heavy".to_string()])
            .unwrap_err()
            .contains("not a number"));
        std::fs::write(&file, "base_mass = \"heavy\"\n").unwrap();
        assert!(Overrides::parse(&[&file], &[]).unwrap_err().contains("base_mass: expected a number, got string"));
        let invalid = Overrides::parse(&[] as &[&Path], &["base_mass=-1".to_string()]).unwrap();
        assert!(invalid
            .model::<Planar4, 7, 7, 4, 2>()
            .unwrap_err()
            .contains("base_mass = -1 must be positive, in [1e-12, 1e6]"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
