//! Which part of a batch one task runs: `--shard I/N`, or the index and
//! count a farm's scheduler gives its array tasks. A material belongs to
//! shard `hash(name) mod N`, so every material lands in exactly one shard
//! whatever the machine, the order or the other materials.

use sha2::{Digest, Sha256};

use matmip::{Error, Result};

/// Task `index` of `count` (0-based).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// The whole batch.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Whether the material named `name` is this shard's.
    pub fn owns(&self, name: &str) -> bool {
        let digest = Sha256::digest(name.as_bytes());
        let mut first = [0u8; 8];
        first.copy_from_slice(&digest[..8]);
        u64::from_le_bytes(first) % self.count == self.index
    }

    /// The shard from `--shard I/N`, else from the environment `var` reads:
    /// Slurm's `SLURM_ARRAY_TASK_ID` (less `SLURM_ARRAY_TASK_MIN`) and
    /// `SLURM_ARRAY_TASK_COUNT`; Google Batch's `BATCH_TASK_INDEX` and
    /// `BATCH_TASK_COUNT`; Kubernetes' `JOB_COMPLETION_INDEX` or AWS
    /// Batch's `AWS_BATCH_JOB_ARRAY_INDEX` with `--shard-count N`. None of
    /// them: the whole batch.
    pub fn resolve(
        flag: Option<&str>,
        shard_count: Option<u64>,
        var: &dyn Fn(&str) -> Option<String>,
    ) -> Result<Shard> {
        let number = |name: &str, text: &str| -> Result<u64> {
            text.trim().parse().map_err(|_| {
                Error::InvalidArgument(format!("{name} = {text:?} is not a whole number"))
            })
        };
        let make = |index: u64, count: u64, from: &str| -> Result<Shard> {
            if count == 0 || index >= count {
                return Err(Error::InvalidArgument(format!(
                    "shard {index}/{count} (from {from}): the index must be below the count"
                )));
            }
            Ok(Shard { index, count })
        };
        if let Some(text) = flag {
            let (i, n) = text.split_once('/').ok_or_else(|| {
                Error::InvalidArgument(format!("--shard {text:?} is not INDEX/COUNT"))
            })?;
            return make(number("--shard", i)?, number("--shard", n)?, "--shard");
        }
        let read =
            |name: &str| -> Result<Option<u64>> { var(name).map(|v| number(name, &v)).transpose() };
        if let Some(id) = read("SLURM_ARRAY_TASK_ID")? {
            let count = read("SLURM_ARRAY_TASK_COUNT")?.or(shard_count).ok_or_else(|| {
                Error::InvalidArgument("SLURM_ARRAY_TASK_ID is set but not SLURM_ARRAY_TASK_COUNT or --shard-count".into())
            })?;
            let min = read("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let index = id.checked_sub(min).ok_or_else(|| {
                Error::InvalidArgument(format!(
                    "SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}"
                ))
            })?;
            return make(index, count, "SLURM_ARRAY_TASK_ID");
        }
        if let Some(index) = read("BATCH_TASK_INDEX")? {
            let count = read("BATCH_TASK_COUNT")?.or(shard_count).ok_or_else(|| {
                Error::InvalidArgument(
                    "BATCH_TASK_INDEX is set but not BATCH_TASK_COUNT or --shard-count".into(),
                )
            })?;
            return make(index, count, "BATCH_TASK_INDEX");
        }
        for name in ["JOB_COMPLETION_INDEX", "AWS_BATCH_JOB_ARRAY_INDEX"] {
            if let Some(index) = read(name)? {
                let count = shard_count.ok_or_else(|| {
                    Error::InvalidArgument(format!(
                        "{name} is set: give the number of tasks with --shard-count"
                    ))
                })?;
                return make(index, count, name);
            }
        }
        if shard_count.is_some() {
            return Err(Error::InvalidArgument(
                "--shard-count needs a task index (JOB_COMPLETION_INDEX or AWS_BATCH_JOB_ARRAY_INDEX)".into(),
            ));
        }
        Ok(Shard::ALL)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(pairs: &'static [(&'static str, &'static str)]) -> impl Fn(&str) -> Option<String> {
        move |name| {
            pairs
                .iter()
                .find(|(k, _)| *k == name)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn every_form_gives_its_shard() {
        let none = env(&[]);
        assert_eq!(Shard::resolve(None, None, &none).unwrap(), Shard::ALL);
        assert_eq!(
            Shard::resolve(Some("2/3"), None, &none).unwrap(),
            Shard { index: 2, count: 3 }
        );
        let slurm = env(&[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "3"),
        ]);
        assert_eq!(
            Shard::resolve(None, None, &slurm).unwrap(),
            Shard { index: 2, count: 4 }
        );
        let google = env(&[("BATCH_TASK_INDEX", "1"), ("BATCH_TASK_COUNT", "2")]);
        assert_eq!(
            Shard::resolve(None, None, &google).unwrap(),
            Shard { index: 1, count: 2 }
        );
        let k8s = env(&[("JOB_COMPLETION_INDEX", "7")]);
        assert_eq!(
            Shard::resolve(None, Some(8), &k8s).unwrap(),
            Shard { index: 7, count: 8 }
        );
        let aws = env(&[("AWS_BATCH_JOB_ARRAY_INDEX", "0")]);
        assert_eq!(
            Shard::resolve(None, Some(3), &aws).unwrap(),
            Shard { index: 0, count: 3 }
        );
        // The flag wins over the environment.
        assert_eq!(
            Shard::resolve(Some("0/2"), None, &slurm).unwrap(),
            Shard { index: 0, count: 2 }
        );
    }

    #[test]
    fn bad_forms_are_errors() {
        let none = env(&[]);
        for flag in ["3/3", "1", "a/2", "0/0"] {
            assert!(Shard::resolve(Some(flag), None, &none).is_err(), "{flag}");
        }
        assert!(Shard::resolve(None, None, &env(&[("JOB_COMPLETION_INDEX", "1")])).is_err());
        assert!(Shard::resolve(None, Some(2), &none).is_err());
        assert!(Shard::resolve(None, None, &env(&[("SLURM_ARRAY_TASK_ID", "x")])).is_err());
    }

    #[test]
    fn shards_partition_the_names() {
        let names: Vec<String> = (0..200).map(|i| format!("lib/material-{i}")).collect();
        let mut owners = vec![0; names.len()];
        for index in 0..3 {
            let shard = Shard { index, count: 3 };
            for (o, n) in owners.iter_mut().zip(&names) {
                *o += shard.owns(n) as u32;
            }
        }
        assert!(owners.iter().all(|&o| o == 1));
        let first = names
            .iter()
            .filter(|n| Shard { index: 0, count: 3 }.owns(n))
            .count();
        assert!((40..=95).contains(&first), "shard 0 holds {first} of 200");
    }
}
