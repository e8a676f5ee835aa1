//! How this process was started: alone, or as one of the ranks of an MPI
//! launcher (`mpirun`, `mpiexec`, `srun`), read from the environment the
//! launchers set before MPI is initialised.

/// The environment variables that carry the rank count: Open MPI's
/// `mpirun`, the PMI ones (MPICH's Hydra, `srun --mpi=pmi2`), a PMIx
/// launch (`srun --mpi=pmix`, which says the count in Slurm's variable),
/// and any `srun` step of several tasks (with no MPI plugin each task
/// would otherwise run the whole job alone).
const SIZE_VARIABLES: [(&str, &str); 4] = [
    ("OMPI_COMM_WORLD_SIZE", "OMPI_COMM_WORLD_SIZE"),
    ("PMI_SIZE", "PMI_SIZE"),
    ("PMIX_RANK", "SLURM_STEP_NUM_TASKS"),
    ("SLURM_STEP_NUM_TASKS", "SLURM_STEP_NUM_TASKS"),
];

/// The rank count a launcher announced, if this process was started by
/// one; 0 when the count is unknown or malformed.
pub fn launcher_ranks() -> Option<usize> {
    launcher_ranks_in(|name| std::env::var(name).ok())
}

/// `launcher_ranks` over any environment (tests).
pub fn launcher_ranks_in(var: impl Fn(&str) -> Option<String>) -> Option<usize> {
    SIZE_VARIABLES.iter().find_map(|&(marker, count)| {
        var(marker)?;
        Some(var(count).and_then(|v| v.trim().parse().ok()).unwrap_or(0))
    })
}

/// Refuse a launch this build cannot serve: K > 1 ranks of a build
/// without the `mpi` feature would each run the whole job over the same
/// folder.
pub fn refuse_without_mpi(ranks: Option<usize>) -> Result<(), String> {
    match ranks {
        Some(k) if k > 1 => Err(format!(
            "started as one of {k} MPI ranks, but this silo was built without MPI: each rank would run the whole job. Build it with `cargo build --release --features mpi` (needs libopenmpi-dev and libclang-dev), or run it without mpirun/srun"
        )),
        _ => Ok(()),
    }
}

/// After MPI is initialised: does it see the ranks the launcher started?
/// `srun` without an MPI plugin starts K singletons of one rank each.
pub fn check_world(launched: Option<usize>, world_size: usize) -> Result<(), String> {
    match launched {
        Some(k) if k > 1 && k != world_size => Err(format!(
            "the launcher started {k} tasks but MPI sees {world_size} rank(s): with srun, give it the MPI plugin (srun --mpi=pmix or --mpi=pmi2; `srun --mpi=list` shows them)"
        )),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_launchers_variables_give_the_rank_count() {
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |n: &str| {
                pairs
                    .iter()
                    .find(|(k, _)| *k == n)
                    .map(|(_, v)| v.to_string())
            }
        };
        assert_eq!(launcher_ranks_in(env(&[])), None);
        assert_eq!(
            launcher_ranks_in(env(&[("OMPI_COMM_WORLD_SIZE", "4")])),
            Some(4)
        );
        assert_eq!(launcher_ranks_in(env(&[("PMI_SIZE", "2")])), Some(2));
        assert_eq!(launcher_ranks_in(env(&[("PMI_SIZE", "x")])), Some(0));
        assert_eq!(
            launcher_ranks_in(env(&[("PMIX_RANK", "1"), ("SLURM_STEP_NUM_TASKS", "8")])),
            Some(8)
        );
        assert_eq!(
            launcher_ranks_in(env(&[("SLURM_NTASKS", "8")])),
            None,
            "a batch script is no launch"
        );
        assert_eq!(
            launcher_ranks_in(env(&[("SLURM_STEP_NUM_TASKS", "8")])),
            Some(8),
            "an srun step of 8 tasks, MPI plugin or not"
        );
        assert!(refuse_without_mpi(None).is_ok());
        assert!(refuse_without_mpi(Some(1)).is_ok());
        assert!(
            refuse_without_mpi(Some(0)).is_ok(),
            "an unknown count may be one"
        );
        let e = refuse_without_mpi(Some(3)).unwrap_err();
        assert!(
            e.contains("3 MPI ranks") && e.contains("--features mpi"),
            "{e}"
        );
    }
}
