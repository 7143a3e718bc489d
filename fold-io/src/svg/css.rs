//! The CSS subset crease-pattern SVGs use: `<style>` rules selected by element, class,
//! element.class and id, and `style` attribute declarations.

use super::tree::{Node, Tree};

#[derive(Clone, Debug)]
pub(crate) enum Selector {
    Element(String),
    Class(String),
    Id(String),
    ElementClass(String, String),
}

impl Selector {
    pub fn specificity(&self) -> u32 {
        match self {
            Selector::Element(_) => 1,
            Selector::Class(_) => 10,
            Selector::ElementClass(..) => 11,
            Selector::Id(_) => 100,
        }
    }

    pub fn matches(&self, node: &Node) -> bool {
        let has_class = |c: &str| {
            node.attr("class")
                .is_some_and(|cl| cl.split_whitespace().any(|x| x == c))
        };
        match self {
            Selector::Element(e) => node.name == *e,
            Selector::Class(c) => has_class(c),
            Selector::Id(i) => node.attr("id") == Some(i.as_str()),
            Selector::ElementClass(e, c) => node.name == *e && has_class(c),
        }
    }
}

pub(crate) struct Rule {
    pub selector: Selector,
    pub order: usize,
    pub decls: Vec<(String, String)>,
}

pub(crate) fn parse_decls(s: &str) -> Vec<(String, String)> {
    s.split(';')
        .filter_map(|d| {
            let (k, v) = d.split_once(':')?;
            let v = v.trim().trim_end_matches("!important").trim();
            Some((k.trim().to_ascii_lowercase(), v.to_string()))
        })
        .filter(|(k, _)| !k.is_empty())
        .collect()
}

fn parse_css(css: &str, rules: &mut Vec<Rule>) {
    // Strip comments.
    let mut text = String::new();
    let mut rest = css;
    while let Some(i) = rest.find("/*") {
        text.push_str(&rest[..i]);
        rest = rest[i + 2..]
            .find("*/")
            .map_or("", |j| &rest[i + 2 + j + 2..]);
    }
    text.push_str(rest);
    let mut rest = text.as_str();
    while let Some(open) = rest.find('{') {
        let Some(close) = rest[open..].find('}') else {
            break;
        };
        let selectors = &rest[..open];
        let body = &rest[open + 1..open + close];
        rest = &rest[open + close + 1..];
        if selectors.trim_start().starts_with('@') {
            continue;
        }
        let decls = parse_decls(body);
        for sel in selectors.split(',') {
            let sel = sel.trim();
            let selector = if let Some(c) = sel.strip_prefix('.') {
                Selector::Class(c.to_string())
            } else if let Some(i) = sel.strip_prefix('#') {
                Selector::Id(i.to_string())
            } else if let Some((e, c)) = sel.split_once('.') {
                Selector::ElementClass(e.to_string(), c.to_string())
            } else if !sel.is_empty() && sel.chars().all(|c| c.is_ascii_alphanumeric() || c == '-')
            {
                Selector::Element(sel.to_string())
            } else {
                continue;
            };
            let order = rules.len();
            rules.push(Rule {
                selector,
                order,
                decls: decls.clone(),
            });
        }
    }
}

/// The rules of every `<style>` element, in document order (the tree is in document order).
pub(crate) fn collect_css(tree: &Tree) -> Vec<Rule> {
    let mut rules = Vec::new();
    for node in tree.nodes.iter().filter(|n| n.name == "style") {
        parse_css(&node.text, &mut rules);
    }
    rules
}
