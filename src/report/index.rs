//! A suite's `index.html`: every case with its verdict and links to its report page and its
//! recording (plain HTML, no script).

use std::fmt::Write as _;

use super::page::escape;

/// One case of a suite, as the index lists it.
#[derive(Debug, Clone, PartialEq)]
pub struct IndexRow {
    pub id: String,
    /// 0 pass, 1 failed, 2 error.
    pub exit_code: u8,
    pub reasons: Vec<String>,
    pub wall_time_s: f64,
    /// The case's report page, relative to the index (failing cases).
    pub page: Option<String>,
    /// Its recording, relative to the index or absolute.
    pub recording: Option<String>,
}

const STYLE: &str = "body{font:14px/1.4 system-ui,sans-serif;margin:20px;color:#1d2330}\
table{border-collapse:collapse}td,th{border-bottom:1px solid #e6e8ec;padding:3px 12px 3px 0;\
text-align:left}.PASS{color:#1f8f3a;font-weight:700}.FAIL,.ERROR{color:#c62828;font-weight:700}";

/// The index page of `rows`, in their order.
pub fn index_page(rows: &[IndexRow]) -> String {
    let failed = rows.iter().filter(|r| r.exit_code != 0).count();
    let mut html = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <title>trussclimb suite: {failed} of {} cases failed</title><style>{STYLE}</style>\
         </head><body><h1>trussclimb suite</h1><p id=\"counts\">{} cases, {} pass, {failed} fail</p>\
         <table id=\"cases\"><tr><th>case</th><th>verdict</th><th>why</th><th>wall time</th>\
         <th>report</th><th>recording</th></tr>\n",
        rows.len(),
        rows.len(),
        rows.len() - failed
    );
    for r in rows {
        let verdict = match r.exit_code {
            0 => "PASS",
            1 => "FAIL",
            _ => "ERROR",
        };
        let a = |href: &Option<String>, text: &str| {
            href.as_ref().map_or(String::new(), |h| {
                format!("<a href=\"{}\">{text}</a>", escape(h))
            })
        };
        let _ = writeln!(
            html,
            "<tr data-case=\"{id}\"><td>{id}</td><td class=\"{verdict}\">{verdict}</td>\
             <td>{}</td><td>{:.2} s</td><td>{}</td><td>{}</td></tr>",
            escape(&r.reasons.join(", ")),
            r.wall_time_s,
            a(&r.page, "page"),
            a(&r.recording, "mcap"),
            id = escape(&r.id),
        );
    }
    html.push_str("</table></body></html>\n");
    html
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_index_lists_every_case_with_its_verdict_and_escaped_links() {
        let rows = [
            IndexRow {
                id: "w/S1/seed1".into(),
                exit_code: 0,
                reasons: vec![],
                wall_time_s: 1.0,
                page: None,
                recording: None,
            },
            IndexRow {
                id: "w/S2/seed1".into(),
                exit_code: 1,
                reasons: vec!["contact".into()],
                wall_time_s: 2.5,
                page: Some("w/S2/seed1.html".into()),
                recording: Some("a&b.mcap".into()),
            },
        ];
        let html = index_page(&rows);
        assert!(html.contains("2 cases, 1 pass, 1 fail"));
        assert!(html.contains("<td class=\"PASS\">PASS</td>"));
        assert!(html.contains("<a href=\"w/S2/seed1.html\">page</a>"));
        assert!(html.contains("href=\"a&amp;b.mcap\""));
        assert_eq!(html.matches("<tr data-case=").count(), 2);
    }
}
