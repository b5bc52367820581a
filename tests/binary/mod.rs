//! The binary end to end: the command line, the report, the golden outputs, hardening against bad input and a fuzz of campaign files.

mod cli;
mod fuzz;
mod golden;
mod hardening;
mod refusals;
mod report;
