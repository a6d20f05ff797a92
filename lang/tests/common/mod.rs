//! Test helpers shared by the files of `lang/tests`. Each test file compiles this module on its
//! own and uses only part of it, hence the `dead_code` allowance.
#![allow(dead_code)]

pub mod exprs;
pub mod programs;
