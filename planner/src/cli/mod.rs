//! One module per subcommand.
pub mod bench;
pub mod bench_suite;
pub mod request;
pub mod run;
