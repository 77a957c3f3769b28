//! Multi-process tests, the latency harness and the soak.
