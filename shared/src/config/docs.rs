//! The key table as people read it: a TOML file with each key's doc and range as a comment
//! above it (`supervisor config default`), and the README's key table.

use super::{keys, CellConfig, Key};

/// `config` as a TOML file, every key preceded by its doc, unit and allowed range. An unset
/// optional key is shown commented out.
pub fn documented_toml(config: &CellConfig) -> String {
    let mut out = String::new();
    let mut section = "";
    for key in keys() {
        let (key_section, field) = key.name.split_once('.').expect("keys are section.field");
        if key_section != section {
            if !section.is_empty() {
                out.push('\n');
            }
            out.push_str(&format!("[{key_section}]\n"));
            section = key_section;
        }
        out.push_str(&format!("# {}\n", describe(key)));
        match (key.toml)(config) {
            Some(value) => out.push_str(&format!("{field} = {value}\n")),
            None => out.push_str(&format!("# {field} = (not set)\n")),
        }
    }
    out
}

/// One line: the doc, then the unit and the range.
fn describe(key: &Key) -> String {
    let unit = if key.unit.is_empty() { String::new() } else { format!(" Unit: {}.", key.unit) };
    format!("{}{unit} Allowed: {}.", key.doc.trim(), key.range)
}

/// The README's configuration table (markdown), one row per key with its default.
pub fn readme_key_table() -> String {
    let defaults = CellConfig::default();
    let mut out = String::from("| key | default | unit | allowed | what it is |\n|---|---|---|---|---|\n");
    for key in keys() {
        let default = (key.toml)(&defaults).map_or("(not set)".to_string(), |v| v.to_string());
        let cells =
            [format!("`{}`", key.name), format!("`{default}`"), key.unit.to_string(), key.range.to_string()];
        let doc = key.doc.trim().replace('|', "\\|");
        out.push_str(&format!("| {} | {doc} |\n", cells.map(|c| c.replace('|', "\\|")).join(" | ")));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const README: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md");
    const BEGIN: &str = "<!-- config keys: generated from shared/src/config, see below -->\n";
    const END: &str = "<!-- end of config keys -->\n";

    /// README.md's key table is the table in code. `CELL_WRITE_README=1 cargo test -p
    /// cell-shared readme` rewrites it.
    #[test]
    fn readme_key_table_matches_the_keys() {
        let readme = std::fs::read_to_string(README).expect("README.md");
        let start = readme.find(BEGIN).expect("README has the key table's begin marker") + BEGIN.len();
        let end = start + readme[start..].find(END).expect("README has the key table's end marker");
        let table = readme_key_table();
        if std::env::var_os("CELL_WRITE_README").is_some() {
            std::fs::write(README, format!("{}{table}{}", &readme[..start], &readme[end..])).unwrap();
            return;
        }
        assert!(
            readme[start..end] == table,
            "README.md's configuration table differs from the keys in shared/src/config: \
             run `CELL_WRITE_README=1 cargo test -p cell-shared readme` and commit README.md"
        );
    }

    #[test]
    fn documented_default_parses_back_to_the_default() {
        let text = documented_toml(&CellConfig::default());
        assert_eq!(CellConfig::from_toml_with_overrides(&text, &[]).unwrap(), CellConfig::default());
        assert!(
            text.contains("# Mass of the part. Unit: kg. Allowed: [0.001, 50].\nmass_kg = 0.8\n"),
            "{text}"
        );
        assert!(text.contains("# tolerance_um = (not set)\n"), "{text}");
    }

    #[test]
    fn every_key_is_listed_once() {
        let names: Vec<&str> = keys().map(|k| k.name).collect();
        let mut unique = names.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(names.len(), unique.len());
        let toml_keys: usize = toml::Value::try_from(CellConfig::default())
            .unwrap()
            .as_table()
            .unwrap()
            .values()
            .map(|section| section.as_table().unwrap().len())
            .sum();
        let unset = keys().filter(|k| (k.toml)(&CellConfig::default()).is_none()).count();
        assert_eq!(unset, 4, "tolerance_um and the truth's part and slide masses and radius are unset");
        assert_eq!(toml_keys + unset, names.len(), "every serialised field has a key");
    }
}
