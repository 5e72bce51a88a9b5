//! `viscera stress`: the stress matrix, as a table or JSON.

use super::*;

/// `viscera stress`: the matrix, as a table or JSON.
pub(crate) fn stress(json: bool) -> ExitCode {
    use viscera::experiments::stress::{stress_matrix, Model, Outcome};
    let cases = stress_matrix();
    if json {
        let v: Vec<Value> = cases
            .iter()
            .map(|c| {
                json!({
                    "name": c.name,
                    "model": c.model.name(),
                    "outcome": c.outcome.name(),
                    "detail": c.detail,
                })
            })
            .collect();
        println!("{}", json!({ "cases": v }));
    } else {
        println!("{:<18} {:<17} {:<9} detail", "case", "model", "outcome");
        for c in &cases {
            println!(
                "{:<18} {:<17} {:<9} {}",
                c.name,
                c.model.name(),
                c.outcome.name(),
                c.detail
            );
        }
    }
    let failed = cases
        .iter()
        .any(|c| c.model == Model::Method && c.outcome == Outcome::Failed);
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
