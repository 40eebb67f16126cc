//! The item catalog: what the robot knows about tagged items (their RFID EPC and box size).

use std::collections::BTreeMap;

/// An RFID tag's Electronic Product Code, as the reader reports it (e.g. hex digits).
#[derive(
    Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(transparent)]
pub struct Epc(pub String);

impl std::fmt::Display for Epc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// The sides of an item's bounding box in metres, in any order; all positive and finite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxDims {
    sides: [f64; 3],
}

impl BoxDims {
    /// Box sides in metres. Returns `None` unless all three are finite and positive.
    pub fn new(sides: [f64; 3]) -> Option<Self> {
        sides
            .iter()
            .all(|s| s.is_finite() && *s > 0.0)
            .then_some(Self { sides })
    }

    /// The sides as given, metres.
    pub fn sides(&self) -> [f64; 3] {
        self.sides
    }

    /// The shortest side `d_s`, metres.
    pub fn shortest(&self) -> f64 {
        self.sides.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// The longest side `d_l`, metres.
    pub fn longest(&self) -> f64 {
        self.sides.iter().copied().fold(0.0, f64::max)
    }

    /// The area of the box's middle face (its shortest and its longest side), m²: the least a
    /// box resting on one of its two larger faces shows on top.
    pub fn middle_face_m2(&self) -> f64 {
        self.shortest() * self.longest()
    }
}

/// One catalogued item.
#[derive(Debug, Clone, PartialEq)]
pub struct CatalogItem {
    /// The item's tag.
    pub epc: Epc,
    /// The item's bounding box.
    pub dims: BoxDims,
    /// A human-readable name, if given.
    pub name: Option<String>,
}

/// Tagged items by EPC.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Catalog {
    items: BTreeMap<Epc, CatalogItem>,
}

impl Catalog {
    /// An empty catalog.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds an item, returning the one it replaced with the same EPC.
    pub fn insert(&mut self, item: CatalogItem) -> Option<CatalogItem> {
        self.items.insert(item.epc.clone(), item)
    }

    /// The item with this EPC.
    pub fn get(&self, epc: &Epc) -> Option<&CatalogItem> {
        self.items.get(epc)
    }

    /// All items, by EPC.
    pub fn iter(&self) -> impl Iterator<Item = &CatalogItem> {
        self.items.values()
    }

    /// How many items.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
}
