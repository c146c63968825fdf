//! Batch evaluation (docs/cli.md, "evaluate --batch"): one design per JSON line in, one JSON
//! line of responses (and optionally the exact Jacobian) or a named error out, for any tool in
//! any language. A bad line gives an error line and never stops the stream.

use super::{FrozenSteps, StudyModel};
use serde_json::{Map, Value, json};

/// A design read from one input line: its values in variable order and the line's `id`.
#[derive(Debug, Clone, PartialEq)]
pub struct LineDesign {
    /// Every variable's value, in the study's variable order (fixed ones at their value).
    pub x: Vec<f64>,
    /// The line's `id` member, echoed in its output (`null` without one).
    pub id: Value,
}

/// Parse one input line: a JSON array of every variable's value or of the free variables'
/// values (in variable order), or an object `{ "name": value, ..., "id": any }` naming every
/// free variable (fixed ones may be left out; given, they must equal their value).
pub fn parse_line(model: &StudyModel, line: &str) -> Result<LineDesign, String> {
    let number = |v: &Value, what: &str| {
        v.as_f64()
            .filter(|f| f.is_finite())
            .ok_or_else(|| format!("{what}: `{v}` is not a finite number"))
    };
    let value: Value = serde_json::from_str(line).map_err(|e| format!("not JSON: {e}"))?;
    match value {
        Value::Array(a) => {
            let vars = &model.study.variables;
            let slots = model.study.value_slots(a.len())?;
            let values = slots
                .iter()
                .zip(&a)
                .map(|(&i, v)| number(v, &vars[i].name))
                .collect::<Result<Vec<f64>, String>>()?;
            let x = design_of_values(model, &values)?;
            Ok(LineDesign { x, id: Value::Null })
        }
        Value::Object(o) => {
            let mut id = Value::Null;
            let mut named = Vec::with_capacity(o.len());
            for (k, v) in &o {
                if k == "id" {
                    id = v.clone();
                    continue;
                }
                if model.study.variable_index(k).is_none() {
                    return Err(unknown_variable(model, k));
                }
                named.push((k.as_str(), number(v, k)?));
            }
            let x = design_of_names(model, &named)?;
            Ok(LineDesign { x, id })
        }
        other => Err(format!(
            "a design is a JSON array of numbers or an object of named variables, not `{other}`"
        )),
    }
}

/// The design of `values`: every variable's value in the study's variable order, or the free
/// variables' values only (fixed ones keep their value); each finite, fixed ones unchanged.
pub fn design_of_values(model: &StudyModel, values: &[f64]) -> Result<Vec<f64>, String> {
    let vars = &model.study.variables;
    let slots = model.study.value_slots(values.len())?;
    let mut x: Vec<f64> = vars.iter().map(|v| v.lower).collect();
    for (&i, &v) in slots.iter().zip(values) {
        if !v.is_finite() {
            return Err(format!("{}: `{v}` is not a finite number", vars[i].name));
        }
        x[i] = v;
    }
    check_fixed(model, &x)?;
    Ok(x)
}

/// The design of named values: every free variable named (fixed ones may be left out; given,
/// they must equal their value), no unknown name, each value finite.
pub fn design_of_names(model: &StudyModel, named: &[(&str, f64)]) -> Result<Vec<f64>, String> {
    let vars = &model.study.variables;
    let mut x: Vec<f64> = vars.iter().map(|v| v.lower).collect();
    let mut given = vec![false; vars.len()];
    for &(k, v) in named {
        let Some(i) = model.study.variable_index(k) else {
            return Err(unknown_variable(model, k));
        };
        if !v.is_finite() {
            return Err(format!("{k}: `{v}` is not a finite number"));
        }
        x[i] = v;
        given[i] = true;
    }
    let missing: Vec<&str> = (0..vars.len())
        .filter(|&i| !vars[i].is_fixed() && !given[i])
        .map(|i| vars[i].name.as_str())
        .collect();
    if !missing.is_empty() {
        return Err(format!("missing variables: {}", missing.join(", ")));
    }
    check_fixed(model, &x)?;
    Ok(x)
}

/// A name that is not one of the study's variables.
fn unknown_variable(model: &StudyModel, name: &str) -> String {
    let known: Vec<&str> = model
        .study
        .variables
        .iter()
        .map(|v| v.name.as_str())
        .collect();
    format!(
        "unknown variable `{name}`; the study's: {}",
        known.join(", ")
    )
}

/// A fixed variable given a value other than its own.
fn check_fixed(model: &StudyModel, x: &[f64]) -> Result<(), String> {
    for (v, &xi) in model.study.variables.iter().zip(x) {
        if v.is_fixed() && xi != v.lower {
            return Err(format!(
                "`{}` is fixed at {} in the study; {xi} given",
                v.name, v.lower
            ));
        }
    }
    Ok(())
}

/// The output of input line `line` (1-based) as one JSON object: `line`, `id`, then either
/// `responses` (every response and the study's expressions by name) and, with `jacobian`,
/// `jacobian` (`wrt`: the variable names; `rows`: each response's and expression's
/// derivatives in that order, exact), or `error` (`kind`: `input` for a line that is not a
/// design of the study, `evaluation` for a design karman cannot evaluate; `message`).
pub fn evaluate_line(model: &StudyModel, line: usize, text: &str, jacobian: bool) -> Value {
    let error = |kind: &str, message: String, id: Value| json!({ "line": line, "id": id, "error": { "kind": kind, "message": message } });
    let design = match parse_line(model, text) {
        Ok(d) => d,
        Err(m) => {
            let id = serde_json::from_str::<Value>(text).ok();
            let id = id.as_ref().and_then(|v| v.get("id")).cloned();
            return error("input", m, id.unwrap_or(Value::Null));
        }
    };
    match responses(model, &design.x, jacobian) {
        Ok((responses, jac)) => {
            let mut out = Map::new();
            out.insert("line".into(), json!(line));
            out.insert("id".into(), design.id);
            out.insert("responses".into(), Value::Object(responses));
            if let Some(j) = jac {
                out.insert("jacobian".into(), j);
            }
            Value::Object(out)
        }
        Err(e) => error("evaluation", e.to_string(), design.id),
    }
}

/// The names of [`outputs`]' values: every response ([`super::Study::responses`] order),
/// then the study's expressions, then the quantities of the constraints that hold in a
/// flight scenario (`QUANTITY@SCENARIO`, [`super::Study::scenario_quantities`]).
pub fn output_names(model: &StudyModel) -> Vec<String> {
    model
        .study
        .responses
        .iter()
        .map(|r| r.name.to_string())
        .chain(model.study.expressions().iter().map(|(n, _)| n.to_string()))
        .chain(
            model
                .study
                .scenario_quantities()
                .into_iter()
                .map(|(n, _, _)| n),
        )
        .collect()
}

/// Every response and expression at `x` ([`output_names`] order) and, with `jacobian`, their
/// exact Jacobian (rows in that order, a column per variable): the values of the adaptive
/// evaluation, as without the Jacobian, and the derivatives on its recorded steps.
pub fn outputs(
    model: &StudyModel,
    x: &[f64],
    jacobian: bool,
) -> Result<(Vec<f64>, Option<nalgebra::DMatrix<f64>>), crate::EvalError> {
    let expressions = model.study.expressions();
    let with_expressions = |r: Vec<f64>| {
        let ex: Vec<f64> = expressions.iter().map(|(_, ex)| ex.eval(x, &r)).collect();
        r.into_iter().chain(ex).collect::<Vec<f64>>()
    };
    if jacobian {
        let (steps, r) = FrozenSteps::record_evaluated(model, x)?;
        let (v, j) = crate::ad::jacobian(&steps.with_expressions(), x)?;
        // (the scenario quantities of the recorded flights: the adaptive ones, bit for bit)
        let n = v.len() - model.study.scenario_quantities().len();
        let mut out = with_expressions(r);
        out.extend_from_slice(&v[n..]);
        Ok((out, Some(j)))
    } else {
        let r = model.responses::<f64>(x)?;
        let scen = model.scenario_responses(x)?;
        let sq = model.scenario_quantities(x, &r, &scen);
        let mut out = with_expressions(r);
        out.extend(sq);
        Ok((out, None))
    }
}

/// Every response and expression by name at `x` and, with `jacobian`, the exact Jacobian.
fn responses(
    model: &StudyModel,
    x: &[f64],
    jacobian: bool,
) -> Result<(Map<String, Value>, Option<Value>), crate::EvalError> {
    let names = output_names(model);
    let (values, jac) = outputs(model, x, jacobian)?;
    let jac = jac.map(|j| {
        let rows: Map<String, Value> = names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.to_string(), json!(j.row(i).iter().collect::<Vec<_>>())))
            .collect();
        let wrt: Vec<&str> = model
            .study
            .variables
            .iter()
            .map(|v| v.name.as_str())
            .collect();
        json!({ "wrt": wrt, "rows": rows })
    });
    let map = names
        .iter()
        .zip(values)
        .map(|(n, v)| (n.to_string(), json!(v)))
        .collect();
    Ok((map, jac))
}
