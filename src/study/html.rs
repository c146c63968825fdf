//! `report.html`: the study report as one self-contained XHTML page (docs/study.md section
//! 4.2): the report's Markdown (headings, paragraphs, lists, pipe tables, inline code and
//! emphasis) as HTML, each figure's SVG inlined where the Markdown links it, no script, no
//! style sheet or font from the network. The page is well-formed XML, so that a browser and
//! an XML parser read it alike.

use super::figures::xml_escape;

const STYLE: &str = "body{font-family:sans-serif;max-width:70em;margin:1em auto;padding:0 1em;line-height:1.4;color:#111}\
table{border-collapse:collapse;margin:0.8em 0;font-size:0.9em}\
th,td{border:1px solid #bbb;padding:0.2em 0.5em}th{background:#eef2f6}\
td.num{text-align:right;font-variant-numeric:tabular-nums}\
code{background:#f3f3f3;padding:0 0.2em}\
figure{margin:1.2em 0}figure svg{max-width:100%;height:auto;border:1px solid #ddd}\
figcaption{font-size:0.9em;color:#333}";

/// Inline Markdown of one line: `code`, **bold**, escaped text.
fn inline(text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix('`')
            && let Some(end) = r.find('`')
        {
            out.push_str("<code>");
            out.push_str(&xml_escape(&r[..end]));
            out.push_str("</code>");
            rest = &r[end + 1..];
            continue;
        }
        if let Some(r) = rest.strip_prefix("**")
            && let Some(end) = r.find("**")
        {
            out.push_str("<strong>");
            out.push_str(&inline(&r[..end]));
            out.push_str("</strong>");
            rest = &r[end + 2..];
            continue;
        }
        // up to the next possible marker (after at least one character)
        let next = rest
            .char_indices()
            .skip(1)
            .find(|(_, c)| *c == '`' || *c == '*')
            .map_or(rest.len(), |(k, _)| k);
        out.push_str(&xml_escape(&rest[..next]));
        rest = &rest[next..];
    }
    out
}

/// Cells of a pipe-table row.
fn cells(line: &str) -> Vec<&str> {
    let t = line.trim();
    let t = t.strip_prefix('|').unwrap_or(t);
    let t = t.strip_suffix('|').unwrap_or(t);
    t.split('|').map(str::trim).collect()
}

/// A Markdown image line `![caption](file)`.
fn image(line: &str) -> Option<(&str, &str)> {
    let r = line.trim().strip_prefix("![")?;
    let (caption, r) = r.split_once("](")?;
    Some((caption, r.strip_suffix(')')?))
}

/// The page: `title`, the report's Markdown `markdown`, and `figures` (file name, SVG text)
/// inlined where the Markdown links them (a link to a file without SVG stays a link).
pub fn page(title: &str, markdown: &str, figures: &[(&str, &str)]) -> String {
    let mut body = String::new();
    let lines: Vec<&str> = markdown.lines().collect();
    let mut i = 0;
    let mut para: Vec<&str> = Vec::new();
    let flush = |para: &mut Vec<&str>, body: &mut String| {
        if !para.is_empty() {
            body.push_str("<p>");
            body.push_str(&inline(&para.join(" ")));
            body.push_str("</p>\n");
            para.clear();
        }
    };
    while i < lines.len() {
        let line = lines[i];
        let t = line.trim();
        if t.is_empty() {
            flush(&mut para, &mut body);
            i += 1;
        } else if let Some(level) =
            (1..=6).find(|&k| t.starts_with(&"#".repeat(k)) && t[k..].starts_with(' '))
        {
            flush(&mut para, &mut body);
            body.push_str(&format!(
                "<h{level}>{}</h{level}>\n",
                inline(t[level..].trim())
            ));
            i += 1;
        } else if let Some((caption, file)) = image(t) {
            flush(&mut para, &mut body);
            match figures.iter().find(|f| f.0 == file) {
                Some((_, svg)) => body.push_str(&format!(
                    "<figure id=\"{}\">\n{}\n<figcaption>{}</figcaption>\n</figure>\n",
                    xml_escape(file),
                    svg.trim(),
                    inline(caption)
                )),
                None => body.push_str(&format!(
                    "<p><a href=\"{}\">{}</a></p>\n",
                    xml_escape(file),
                    inline(caption)
                )),
            }
            i += 1;
        } else if t.starts_with('|')
            && lines
                .get(i + 1)
                .is_some_and(|n| n.trim().starts_with("|-") || n.trim().starts_with("|:"))
        {
            flush(&mut para, &mut body);
            let right: Vec<bool> = cells(lines[i + 1])
                .iter()
                .map(|c| c.ends_with(':'))
                .collect();
            body.push_str("<table>\n<thead><tr>");
            for c in cells(t) {
                body.push_str(&format!("<th>{}</th>", inline(c)));
            }
            body.push_str("</tr></thead>\n<tbody>\n");
            i += 2;
            while i < lines.len() && lines[i].trim().starts_with('|') {
                body.push_str("<tr>");
                for (k, c) in cells(lines[i]).into_iter().enumerate() {
                    if right.get(k).copied().unwrap_or(false) {
                        body.push_str(&format!("<td class=\"num\">{}</td>", inline(c)));
                    } else {
                        body.push_str(&format!("<td>{}</td>", inline(c)));
                    }
                }
                body.push_str("</tr>\n");
                i += 1;
            }
            body.push_str("</tbody>\n</table>\n");
        } else if t.starts_with("- ") {
            flush(&mut para, &mut body);
            body.push_str("<ul>\n");
            while i < lines.len() && lines[i].trim().starts_with("- ") {
                body.push_str(&format!("<li>{}</li>\n", inline(&lines[i].trim()[2..])));
                i += 1;
            }
            body.push_str("</ul>\n");
        } else {
            para.push(t);
            i += 1;
        }
    }
    flush(&mut para, &mut body);
    format!(
        "<!DOCTYPE html>\n<html xmlns=\"http://www.w3.org/1999/xhtml\" lang=\"en\">\n<head>\n<meta charset=\"utf-8\"/>\n<title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n{body}</body>\n</html>\n",
        xml_escape(title)
    )
}
