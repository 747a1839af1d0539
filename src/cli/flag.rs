//! A library error given the command-line flag of the parameter it names.

/// `e` as a command-line error: an [`brume::Error::Parameter`] gets its flag as context
/// (`d_ref` → `--d-ref: parameter `d_ref`: …`), any other error is passed on as is.
pub fn with_flag(e: brume::Error) -> anyhow::Error {
    match &e {
        brume::Error::Parameter { name, .. } => {
            let flag = format!("--{}", name.replace('_', "-"));
            anyhow::Error::new(e).context(flag)
        }
        _ => e.into(),
    }
}
