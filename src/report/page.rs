//! The page: `assets/report/page.html` with the stylesheet, the vendored libraries
//! (assets/vendor/), the page's script (assets/report/report.js) and the data inlined, so the
//! one file works offline.

use super::data::ReportData;

const TEMPLATE: &str = include_str!("../../assets/report/page.html");
const STYLE: &str = include_str!("../../assets/report/report.css");
const SCRIPT: &str = include_str!("../../assets/report/report.js");
const UPLOT_CSS: &str = include_str!("../../assets/vendor/uplot/uPlot.min.css");
const UPLOT_JS: &str = include_str!("../../assets/vendor/uplot/uPlot.iife.min.js");
const THREE_JS: &str = include_str!("../../assets/vendor/three/three.module.min.js");

/// `text` with `&`, `<`, `>` and `"` escaped for HTML text and attribute values.
pub(crate) fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The template with each `{{KEY}}` replaced; only the template is scanned, never a value.
fn fill(template: &str, values: &[(&str, &str)]) -> String {
    let mut out =
        String::with_capacity(template.len() + values.iter().map(|v| v.1.len()).sum::<usize>());
    let mut rest = template;
    while let Some(at) = rest.find("{{") {
        out.push_str(&rest[..at]);
        let after = &rest[at + 2..];
        match after.find("}}").and_then(|end| {
            let key = &after[..end];
            values
                .iter()
                .find(|(k, _)| *k == key)
                .map(|(_, v)| (end, *v))
        }) {
            Some((end, v)) => {
                out.push_str(v);
                rest = &after[end + 2..];
            }
            None => {
                out.push_str("{{");
                rest = after;
            }
        }
    }
    out.push_str(rest);
    out
}

/// The data as JSON that is safe inside a `<script>` element: `<` (only ever inside JSON
/// strings) is written `\u003c`, so no `</script>` or `<!--` can appear.
fn script_json(data: &ReportData) -> String {
    serde_json::to_string(data)
        .expect("the report's data is plain JSON")
        .replace('<', "\\u003c")
}

/// The report page of `data`, self-contained.
pub fn html_page(data: &ReportData) -> String {
    let title = format!("trussclimb report: {}", data.source);
    let json = script_json(data);
    fill(
        TEMPLATE,
        &[
            ("TITLE", &escape(&title)),
            ("UPLOT_CSS", UPLOT_CSS),
            ("STYLE", STYLE),
            ("UPLOT_JS", UPLOT_JS),
            ("THREE_JS", THREE_JS),
            ("DATA", &json),
            ("SCRIPT", SCRIPT),
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fill_replaces_known_keys_of_the_template_only() {
        let out = fill("a {{X}} b {{Y}} {{", &[("X", "{{Y}}"), ("Y", "2")]);
        assert_eq!(out, "a {{Y}} b 2 {{");
    }

    #[test]
    fn no_inlined_text_can_end_its_script_element() {
        for (name, text) in [
            ("uPlot", UPLOT_JS),
            ("three", THREE_JS),
            ("report.js", SCRIPT),
            ("uPlot css", UPLOT_CSS),
            ("report.css", STYLE),
        ] {
            let lower = text.to_ascii_lowercase();
            assert!(!lower.contains("</script"), "{name} holds </script");
            assert!(!lower.contains("</style"), "{name} holds </style");
            assert!(!lower.contains("<!--"), "{name} holds <!--");
        }
    }
}
