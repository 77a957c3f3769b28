//! The 1 kHz controller of the da Vinci motion stack.
