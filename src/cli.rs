//! What the two command lines (`silo`, `silo-tools`) share at start-up:
//! HDF5's file locking off before anything else, and clap's usage errors
//! as one line.

use std::process::ExitCode;

/// Parse the command line of `program` into `T`. `--help` and `--version`
/// print and exit 0; a usage error prints one line (clap's reason, without
/// the usage block) and gives exit code 2 to return.
pub fn parse<T: clap::Parser>(program: &str) -> Result<T, ExitCode> {
    // Before any thread or HDF5 call: a reader of our files must never stop a job.
    crate::io::without_hdf5_file_locking();
    match T::try_parse() {
        Ok(c) => Ok(c),
        Err(e)
            if !e.use_stderr()
                || e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand =>
        {
            e.exit()
        }
        Err(e) => {
            let text = e.to_string();
            // The reason is clap's first paragraph (it may list several
            // missing arguments on following lines).
            let para = text.split("\n\n").next().unwrap_or("bad arguments");
            let joined = para.split_whitespace().collect::<Vec<_>>().join(" ");
            let reason = joined.trim_start_matches("error: ");
            eprintln!("{program}: {reason} (see {program} --help)");
            Err(ExitCode::from(2))
        }
    }
}
