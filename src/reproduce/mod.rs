//! Recomputes every published figure the mechanics models can produce and compares it with the
//! dissertation: paper value | computed | deviation | status, with a one-line reason.
//!
//! Statuses: **reproduced** (within the stated tolerance, from independent inputs),
//! **consistent by construction** (agrees, but only because a parameter was fitted to the same
//! table or the statement follows from the equation's structure: not independent evidence),
//! **reproduced, claim fails** (the printed value follows, the conclusion the text draws from it
//! does not), **differs** (the model gives another value; the note says by how much and why),
//! **not reproducible** (the published number cannot follow from the printed equations and data,
//! e.g. because the text contradicts itself). Notes say what a row checks and what it does not.
//! No constant here exists to force a match: where a figure needs a parameter the text does not
//! give (Table 3.6's effective modulus and friction moment), that parameter is *identified* from
//! the table by least squares and reported as such.

mod kinematics_figures;
mod mechanics_figures;

pub use mechanics_figures::mechanics_rows;

/// Every comparison row: mechanics (Tables 2.8, 3.5, 3.6, Cases 1–8), then kinematics and
/// design (Tables 3.2, 3.4, 2.8's optimum).
pub fn all_rows() -> Result<Vec<Row>, crate::mechanics::MechanicsError> {
    let mut rows = mechanics_rows()?;
    match kinematics_figures::rows() {
        Ok(k) => rows.extend(k),
        Err(e) => {
            return Err(crate::mechanics::MechanicsError::NotConverged {
                what: "kinematics figures",
                reason: e,
            })
        }
    }
    Ok(rows)
}

use crate::output::{Cell, Table};
use serde::Serialize;

/// Outcome of one comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// Within the stated tolerance, from independent inputs.
    Reproduced,
    /// Agrees only because a parameter was fitted to the same figure (or the statement is a
    /// property of the equation itself): not independent evidence.
    ConsistentByConstruction,
    /// The printed value reproduces; the claim the text makes with it does not hold.
    ClaimFails,
    /// The model gives another value; the note says by how much and why.
    Differs,
    /// The published number cannot follow from the printed equations and data.
    NotReproducible,
}

impl Status {
    /// Every status, in the order of the summary line.
    pub const ALL: [Status; 5] = [
        Status::Reproduced,
        Status::ConsistentByConstruction,
        Status::ClaimFails,
        Status::Differs,
        Status::NotReproducible,
    ];

    /// The status as printed in tables and summaries (e.g. `reproduced, claim fails`).
    pub fn name(self) -> &'static str {
        match self {
            Status::Reproduced => "reproduced",
            Status::ConsistentByConstruction => "consistent by construction",
            Status::ClaimFails => "reproduced, claim fails",
            Status::Differs => "differs",
            Status::NotReproducible => "not reproducible",
        }
    }
}

/// "N figures: a reproduced, b consistent by construction, …" for a summary line.
pub fn summary(rows: &[Row]) -> String {
    let parts: Vec<String> = Status::ALL
        .iter()
        .map(|&s| {
            format!(
                "{} {}",
                rows.iter().filter(|r| r.status == s).count(),
                s.name()
            )
        })
        .collect();
    format!("{} figures: {}", rows.len(), parts.join(", "))
}

/// A published value: a number, or a statement.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Published {
    /// A number, in the row's `quantity` unit.
    Num(f64),
    /// A statement (e.g. `good agreement`), or `not given`.
    Text(String),
}

/// One comparison row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// Where the figure is printed ("Table 2.8").
    pub source: String,
    /// What is compared, with its unit.
    pub quantity: String,
    /// The published value.
    pub paper: Published,
    /// Computed with the reading/parameters named in the note.
    pub computed: Option<f64>,
    /// Computed with the parameters as the dissertation states them, where that differs.
    pub computed_as_stated: Option<f64>,
    /// The outcome of the comparison.
    pub status: Status,
    /// One line: what the row checks, and why it has its status.
    pub note: String,
    /// Decimals to print.
    #[serde(skip)]
    pub decimals: usize,
}

impl Row {
    /// computed − paper, when both are numbers.
    pub fn deviation(&self) -> Option<f64> {
        match (&self.paper, self.computed) {
            (Published::Num(p), Some(c)) => Some(c - p),
            _ => None,
        }
    }
}

/// The rows as a table.
pub fn table(rows: &[Row]) -> Table {
    let mut t = Table::new(
        "Dissertation figures recomputed by tendon-bench",
        &[
            "source",
            "quantity",
            "paper",
            "computed",
            "as stated",
            "deviation",
            "status",
            "note",
        ],
    );
    for r in rows {
        let d = r.decimals;
        let opt = |v: Option<f64>| v.map(|x| Cell::num(x, d)).unwrap_or_else(|| "".into());
        t.push(vec![
            r.source.clone().into(),
            r.quantity.clone().into(),
            match &r.paper {
                Published::Num(v) => Cell::num(*v, d),
                Published::Text(s) => s.clone().into(),
            },
            opt(r.computed),
            opt(r.computed_as_stated),
            opt(r.deviation()),
            r.status.name().into(),
            r.note.clone().into(),
        ]);
    }
    t
}
