//! The options every subcommand sees, in their own file so subcommands need not reach back
//! into the dispatcher.

/// Options every command sees.
#[derive(Clone, Copy, Debug)]
pub struct Global {
    pub quiet: bool,
}
