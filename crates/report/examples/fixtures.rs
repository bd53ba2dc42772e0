//! Draws every figure of the test fixtures into a folder, to look at them:
//! `cargo run -p report --example fixtures -- OUT`.

use std::path::Path;

fn main() -> Result<(), report::ReportError> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "report-fixtures".into());
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    for name in ["ablation", "curriculum"] {
        let options = report::ReportOptions {
            out: Some(Path::new(&out).join(name)),
            ..report::ReportOptions::new(fixtures.join(name))
        };
        let report = report::build_report(&options)?;
        print!("{}", report.tables);
        println!("{name}: {} files in {out}/{name}", report.files.len());
    }
    Ok(())
}
