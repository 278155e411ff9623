//! Errors of the print-process model, each carrying the file, line, column and value involved.

use thiserror::Error;

/// What went wrong reading, checking, fitting or evaluating a print-process model.
///
/// Line numbers are 1-based lines of the CSV file (line 1 is the header).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PrintingError {
    #[error("cannot read {path}: {message}")]
    Io { path: String, message: String },
    #[error("{path}, line {line}: malformed CSV: {message}")]
    Csv {
        path: String,
        line: u64,
        message: String,
    },
    #[error("{path}, line 1 (header): missing factor column `{column}`; the header has: {found}")]
    MissingColumn {
        path: String,
        column: String,
        found: String,
    },
    #[error(
        "{path}, line 1 (header): column `{column}` appears twice (columns {first} and {second})"
    )]
    DuplicateColumn {
        path: String,
        column: String,
        first: usize,
        second: usize,
    },
    #[error(
        "{path}, line {line}, column {column_index} `{column}`: unknown level '{value}' \
         (expected one of: {expected}; pass --any-levels to take levels from the data)"
    )]
    UnknownLevel {
        path: String,
        line: u64,
        column: String,
        column_index: usize,
        value: String,
        expected: String,
    },
    #[error(
        "{path}, line {line}, column {column_index} `{column}`: '{value}' is not a number \
         (leave the cell empty or write NA for a missing measurement)"
    )]
    NonNumeric {
        path: String,
        line: u64,
        column: String,
        column_index: usize,
        value: String,
    },
    #[error(
        "{path}, column `{column}`: factor has a single level '{level}' on every one of the {rows} \
         rows used (lines {first_line}–{last_line}){context}; its effect cannot be estimated — \
         remove the factor (--factors) or add parts printed at another level"
    )]
    FactorHasOneLevel {
        path: String,
        column: String,
        level: String,
        rows: usize,
        first_line: u64,
        last_line: u64,
        context: String,
    },
    #[error("{path}: no response column found; expected one of {expected} or --response NAME; the header has: {found}")]
    NoResponses {
        path: String,
        expected: String,
        found: String,
    },
    #[error("{path}: response column `{column}` not found; the header has: {found}")]
    MissingResponse {
        path: String,
        column: String,
        found: String,
    },
    #[error("unknown factor `{name}`; known factors: {expected}")]
    UnknownFactor { name: String, expected: String },
    #[error("response `{response}`: {n} observations cannot fit {p} parameters (need at least {needed})")]
    TooFewObservations {
        response: String,
        n: usize,
        p: usize,
        needed: usize,
    },
    #[error(
        "response `{response}`: the effect of {factor} = {level} cannot be estimated: it is aliased \
         with the factors before it (the design confounds them; {detail})"
    )]
    NotEstimable {
        response: String,
        factor: String,
        level: String,
        detail: String,
    },
    #[error("{source_name}, line {line}: {message}")]
    Coefficients {
        source_name: String,
        line: u64,
        message: String,
    },
    #[error("Eq {equation} ({response}): no coefficient for {factor} = {level}")]
    MissingCoefficient {
        equation: String,
        response: String,
        factor: String,
        level: String,
    },
    #[error("the coefficients are inconsistent and --inconsistent fail was given: {summary}")]
    Inconsistent { summary: String },
    #[error("invalid parameter {name} = '{value}': {expected}")]
    InvalidParameter {
        name: String,
        value: String,
        expected: String,
    },
    /// A command-line value refused (the message names the flag, value and bound).
    #[error(transparent)]
    Value(#[from] crate::input::values::ValueError),
}

pub type Result<T> = std::result::Result<T, PrintingError>;
