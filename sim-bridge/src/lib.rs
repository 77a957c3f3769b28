//! The simulated world of the da Vinci motion stack.
