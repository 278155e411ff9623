//! Errors of the print-process model, each carrying the file, line, column and value involved.

use thiserror::Error;

/// What went wrong reading, checking, fitting or evaluating a print-process model.
///
/// Line numbers are 1-based lines of the CSV file (line 1 is the header).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PrintingError {
    /// A file could not be read.
    #[error("cannot read {path}: {message}")]
    Io {
        /// The file that could not be read.
        path: String,
        /// The reader's message.
        message: String,
    },
    /// A measurement file is not well-formed CSV.
    #[error("{path}, line {line}: malformed CSV: {message}")]
    Csv {
        /// The file concerned.
        path: String,
        /// The line (1-based) where parsing failed (0 when unknown).
        line: u64,
        /// The CSV parser's message.
        message: String,
    },
    /// A factor column is absent from the measurement file's header.
    #[error("{path}, line 1 (header): missing factor column `{column}`; the header has: {found}")]
    MissingColumn {
        /// The file concerned.
        path: String,
        /// The factor column that is missing.
        column: String,
        /// The header's columns, for the message.
        found: String,
    },
    /// Two header columns have the same name.
    #[error(
        "{path}, line 1 (header): column `{column}` appears twice (columns {first} and {second})"
    )]
    DuplicateColumn {
        /// The file concerned.
        path: String,
        /// The repeated column name.
        column: String,
        /// Position (1-based) of its first occurrence.
        first: usize,
        /// Position (1-based) of its second occurrence.
        second: usize,
    },
    /// A factor cell holds a level the factor does not have.
    #[error(
        "{path}, line {line}, column {column_index} `{column}`: unknown level '{value}' \
         (expected one of: {expected}; pass --any-levels to take levels from the data)"
    )]
    UnknownLevel {
        /// The file concerned.
        path: String,
        /// The line (1-based) of the bad cell.
        line: u64,
        /// The factor column's name.
        column: String,
        /// The column's position (1-based).
        column_index: usize,
        /// The cell's text (`(empty cell)` for an empty one).
        value: String,
        /// The factor's levels, comma-separated.
        expected: String,
    },
    /// A response cell is neither a finite number nor a missing-value mark (empty, `NA`, `-`…).
    #[error(
        "{path}, line {line}, column {column_index} `{column}`: '{value}' is not a number \
         (leave the cell empty or write NA for a missing measurement)"
    )]
    NonNumeric {
        /// The file concerned.
        path: String,
        /// The line (1-based) of the bad cell.
        line: u64,
        /// The response column's name.
        column: String,
        /// The column's position (1-based).
        column_index: usize,
        /// The cell's text.
        value: String,
    },
    /// A factor takes one level on every row used, so its effect cannot be estimated.
    #[error(
        "{path}, column `{column}`: factor has a single level '{level}' on every one of the {rows} \
         rows used (lines {first_line}–{last_line}){context}; its effect cannot be estimated — \
         remove the factor (--factors) or add parts printed at another level"
    )]
    FactorHasOneLevel {
        /// The file concerned.
        path: String,
        /// The factor's column.
        column: String,
        /// The only level it takes.
        level: String,
        /// Rows used in the fit.
        rows: usize,
        /// The line (1-based) of the first row used.
        first_line: u64,
        /// The line (1-based) of the last row used.
        last_line: u64,
        /// How many parts were left out for lacking the response, or empty.
        context: String,
    },
    /// The measurement file has none of the standard response columns.
    #[error("{path}: no response column found; expected one of {expected} or --response NAME; the header has: {found}")]
    NoResponses {
        /// The file concerned.
        path: String,
        /// The standard response columns, comma-separated.
        expected: String,
        /// The header's columns, for the message.
        found: String,
    },
    /// The response column asked for (`--response`) is not in the header.
    #[error("{path}: response column `{column}` not found; the header has: {found}")]
    MissingResponse {
        /// The file concerned.
        path: String,
        /// The response column asked for.
        column: String,
        /// The header's columns, for the message.
        found: String,
    },
    /// A factor name asked for is not one of the known factors.
    #[error("unknown factor `{name}`; known factors: {expected}")]
    UnknownFactor {
        /// The name given.
        name: String,
        /// The known factors, comma-separated.
        expected: String,
    },
    /// A response has too few observations for the model's parameters.
    #[error("response `{response}`: {n} observations cannot fit {p} parameters (need at least {needed})")]
    TooFewObservations {
        /// The response concerned.
        response: String,
        /// Observations available.
        n: usize,
        /// Parameters of the model.
        p: usize,
        /// Observations needed (p + 1, for one residual degree of freedom).
        needed: usize,
    },
    /// A level's effect is aliased with earlier factors (the design confounds them).
    #[error(
        "response `{response}`: the effect of {factor} = {level} cannot be estimated: it is aliased \
         with the factors before it (the design confounds them; {detail})"
    )]
    NotEstimable {
        /// The response being fitted.
        response: String,
        /// The factor of the aliased effect.
        factor: String,
        /// The level of the aliased effect.
        level: String,
        /// Where it happened (number of parts, or the reduced model).
        detail: String,
    },
    /// A coefficient file or Table 2.9 could not be parsed.
    #[error("{source_name}, line {line}: {message}")]
    Coefficients {
        /// The file name (or bundled source) concerned.
        source_name: String,
        /// The line (1-based) of the problem (0 when unknown).
        line: u64,
        /// What is wrong.
        message: String,
    },
    /// An equation lacks the coefficient for a level it is evaluated at.
    #[error("Eq {equation} ({response}): no coefficient for {factor} = {level}")]
    MissingCoefficient {
        /// The equation number (`2.7` …) or `fit`.
        equation: String,
        /// The response the equation predicts.
        response: String,
        /// The factor without a coefficient.
        factor: String,
        /// The level without a coefficient.
        level: String,
    },
    /// The coefficients fail the sum-to-zero check and `--inconsistent fail` was given.
    #[error("the coefficients are inconsistent and --inconsistent fail was given: {summary}")]
    Inconsistent {
        /// Every sum-to-zero violation, `; `-separated.
        summary: String,
    },
    /// A parameter (an override, a dimension, the coefficient set) is refused.
    #[error("invalid parameter {name} = '{value}': {expected}")]
    InvalidParameter {
        /// The parameter's name.
        name: String,
        /// The value given.
        value: String,
        /// What a valid value is.
        expected: String,
    },
    /// A command-line value refused (the message names the flag, value and bound).
    #[error(transparent)]
    Value(#[from] crate::input::values::ValueError),
}

/// A result whose error is a [`PrintingError`].
pub type Result<T> = std::result::Result<T, PrintingError>;
