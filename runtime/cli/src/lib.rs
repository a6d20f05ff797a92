//! The `ccl` command-line tool.
