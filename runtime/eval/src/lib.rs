//! ccl-runtime
