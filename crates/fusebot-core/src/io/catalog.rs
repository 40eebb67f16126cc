//! The item catalog file `catalog.toml`: one `[[item]]` per tagged item with `epc`,
//! `dims_m = [a, b, c]` (metres) and an optional `name`.

use super::error::{ScanError, read_text, write_bytes};
use super::fields::{Doc, parse_toml, toml_floats, toml_string};
use crate::catalog::{Catalog, CatalogItem, Epc};
use std::path::Path;

/// Reads `catalog.toml`.
pub fn read_catalog(path: &Path) -> Result<Catalog, ScanError> {
    parse_catalog(path, &read_text(path, "item catalog")?)
}

/// Parses the text of a `catalog.toml`; `path` names the file in errors only.
pub fn parse_catalog(path: &Path, text: &str) -> Result<Catalog, ScanError> {
    let value = parse_toml(path, text)?;
    let doc = Doc::new(path, &value);
    let mut catalog = Catalog::new();
    let Some(items) = doc.get("item") else {
        return Ok(catalog);
    };
    let items = items
        .as_array()
        .ok_or_else(|| doc.err("item", items, "expected [[item]] tables"))?;
    for (i, item) in items.iter().enumerate() {
        let name = format!("item[{i}]");
        if !item.is_object() {
            return Err(doc.err(&name, item, "expected a table"));
        }
        let sub = Doc::new(path, item);
        let prefixed = |e: ScanError| e.within(&name);
        let epc = Epc(sub.str("epc").map_err(prefixed)?.to_owned());
        let dims = sub.box_dims("dims_m").map_err(prefixed)?;
        let item_name = sub.str_opt("name").map_err(prefixed)?.map(str::to_owned);
        if catalog
            .insert(CatalogItem {
                epc: epc.clone(),
                dims,
                name: item_name,
            })
            .is_some()
        {
            return Err(ScanError::field(
                path,
                format!("{name}.epc"),
                &epc.0,
                "duplicate EPC",
            ));
        }
    }
    Ok(catalog)
}

/// Writes `catalog.toml`.
pub fn write_catalog(path: &Path, catalog: &Catalog) -> Result<(), ScanError> {
    write_bytes(path, catalog_toml(catalog).as_bytes())
}

/// The TOML text of a catalog, as [`write_catalog`] writes it.
pub fn catalog_toml(catalog: &Catalog) -> String {
    let mut out = String::from("# Tagged items: EPC and bounding-box sides in metres.\n");
    for item in catalog.iter() {
        out.push_str(&format!(
            "\n[[item]]\nepc = {}\ndims_m = {}\n",
            toml_string(&item.epc.0),
            toml_floats(item.dims.sides())
        ));
        if let Some(n) = &item.name {
            out.push_str(&format!("name = {}\n", toml_string(n)));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Parses the text as a `catalog.toml` (no file: the tests run in parallel threads of one
    /// process, so a shared scratch file would race).
    fn parse(text: &str) -> Result<Catalog, ScanError> {
        parse_catalog(Path::new("catalog.toml"), text)
    }

    #[test]
    fn epcs_and_names_with_control_characters_read_back() {
        // Was written in Rust's escapes (`"\u{7}"`), which TOML refuses.
        let mut catalog = Catalog::new();
        catalog.insert(CatalogItem {
            epc: Epc("E\u{7}\"1\\".into()),
            dims: crate::catalog::BoxDims::new([0.1, 0.2, 1.0]).unwrap(),
            name: Some("box\u{1b}[0m\n".into()),
        });
        let text = catalog_toml(&catalog);
        assert_eq!(
            parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}")),
            catalog
        );
    }

    #[test]
    fn absurd_item_dims_are_refused_by_name() {
        let e = parse("[[item]]\nepc = \"A\"\ndims_m = [0.1, 0.1, 0.1]\n[[item]]\nepc = \"B\"\ndims_m = [1e308, 0.1, 0.1]\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("catalog.toml") && e.contains("item[1].dims_m[0]") && e.contains("1e308"),
            "{e}"
        );
    }
}
