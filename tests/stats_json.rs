//! `-stats_json` records validate against docs/stats.schema.json (with a
//! validator for the keywords the schema uses) for every structure, and
//! carry the statistics block's numbers.

mod common;

use common::*;
use serde_json::Value;

/// Checks `value` against `schema`: type, const, enum, required,
/// properties, additionalProperties, items and minimum, the keywords the
/// schema is written in. Returns the first violation, with its path.
fn validate(value: &Value, schema: &Value, path: &str) -> Result<(), String> {
    let fail = |what: String| Err(format!("{path}: {what}"));
    if let Some(types) = schema.get("type") {
        let types: Vec<&str> = match types {
            Value::String(t) => vec![t.as_str()],
            Value::Array(ts) => ts.iter().filter_map(Value::as_str).collect(),
            _ => return fail("a bad type in the schema".into()),
        };
        let is = |t: &str| match t {
            "object" => value.is_object(),
            "array" => value.is_array(),
            "string" => value.is_string(),
            "integer" => value.is_u64() || value.is_i64(),
            "number" => value.is_number(),
            "null" => value.is_null(),
            "boolean" => value.is_boolean(),
            _ => false,
        };
        if !types.iter().any(|t| is(t)) {
            return fail(format!("expected {types:?}, found {value}"));
        }
    }
    if let Some(c) = schema.get("const")
        && c != value
    {
        return fail(format!("expected {c}, found {value}"));
    }
    if let Some(Value::Array(options)) = schema.get("enum")
        && !options.contains(value)
    {
        return fail(format!("expected one of {options:?}, found {value}"));
    }
    if let (Some(min), Some(v)) = (schema.get("minimum").and_then(Value::as_f64), value.as_f64())
        && v < min
    {
        return fail(format!("{v} is below the minimum {min}"));
    }
    if let Value::Object(fields) = value {
        for key in schema.get("required").and_then(Value::as_array).into_iter().flatten() {
            let key = key.as_str().unwrap();
            if !fields.contains_key(key) {
                return fail(format!("`{key}` is missing"));
            }
        }
        let properties = schema.get("properties").and_then(Value::as_object);
        for (key, v) in fields {
            match properties.and_then(|p| p.get(key)) {
                Some(s) => validate(v, s, &format!("{path}.{key}"))?,
                None if schema.get("additionalProperties") == Some(&Value::Bool(false)) => {
                    return fail(format!("`{key}` is not in the schema"));
                }
                None => {}
            }
        }
    }
    if let (Value::Array(items), Some(s)) = (value, schema.get("items")) {
        for (k, item) in items.iter().enumerate() {
            validate(item, s, &format!("{path}[{k}]"))?;
        }
    }
    Ok(())
}

#[test]
fn records_validate_against_the_schema_for_every_structure() {
    let schema: Value = serde_json::from_str(
        &std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/stats.schema.json"))
            .unwrap(),
    )
    .unwrap();
    // The validator catches what it should.
    let bad: Value = serde_json::json!({"format": "gridtrace-stats-1"});
    assert!(validate(&bad, &schema, "$").unwrap_err().contains("is missing"));

    let dir = scratch_dir("stats-json");
    let scene = scenes_dir().join("assignment6/scene6_05_bunny_mesh_1k.txt");
    for (name, flags) in [
        ("linear", vec!["-accel", "linear"]),
        ("grid", vec!["-grid", "10", "10", "10"]),
        ("nested", vec!["-accel", "nested"]),
        ("octree", vec!["-accel", "octree"]),
        ("bvh", vec!["-accel", "bvh", "-jittered_samples", "4"]),
    ] {
        let mut args = vec![
            "-input",
            scene.to_str().unwrap(),
            "-size",
            "60",
            "40",
            "-output",
            "o.png",
        ];
        args.extend(flags);
        args.extend(["-stats_json", "s.json"]);
        let o = gridtrace(&args, &dir);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let record: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("s.json")).unwrap()).unwrap();
        validate(&record, &schema, "$").unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(record["structure"]["name"], name);
        let block = String::from_utf8_lossy(&o.stdout).to_string();
        let number = |label: &str| -> u64 {
            let line = block.lines().find(|l| l.trim_start().starts_with(label)).unwrap();
            line.split_whitespace().last().unwrap().parse().unwrap()
        };
        let counters = &record["counters"];
        assert_eq!(counters["intersections"], number("total intersections"), "{name}");
        assert_eq!(counters["cells_traversed"], number("total cells traversed"), "{name}");
        assert_eq!(counters["shadow_rays"], number("num shadow rays"), "{name}");
        let seconds = &record["seconds"];
        let sum: f64 = ["parse", "flatten", "build"]
            .iter()
            .map(|k| seconds[k].as_f64().unwrap())
            .sum();
        assert!((seconds["first_pixel"].as_f64().unwrap() - sum).abs() < 1e-6, "{name}");
        if name == "grid" {
            assert_eq!(record["structure"]["grid_cells"], serde_json::json!([10, 10, 10]));
        }
        let octree_nodes = record["structure"]["octree_nodes"].as_u64().unwrap();
        assert_eq!(
            octree_nodes > 1,
            name == "octree",
            "{name}: {octree_nodes} octree nodes"
        );
        // The 1k bunny: leaves of at most 8 primitives under nodes of 4 or
        // 8 children take at least three levels, and far fewer than 60.
        let bvh_depth = record["structure"]["bvh_depth"].as_u64().unwrap();
        if name == "bvh" {
            assert!((3..=30).contains(&bvh_depth), "BVH depth {bvh_depth}");
        } else {
            assert_eq!(bvh_depth, 0, "{name}");
        }
        if name == "octree" {
            assert!(record["structure"]["octree_depth"].as_u64().unwrap() >= 2);
        }
    }
}
