//! One module per subcommand: its arguments and the handler that turns them into library calls.
pub mod replay;
pub mod report;
