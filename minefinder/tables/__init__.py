"""Tables layer: the calibration table's file format and checks, its fitted laws and its interpolating model.

``from minefinder.tables import load_default_table`` is the public path.
"""

from .format import (DEFAULT_NAME, FORMAT, SCHEMA_VERSION, Table, available_default_tables, default_table_path,
                     load_default_table, load_table, make_table, resolve_table, save_table, shipped_table,
                     shipped_table_dir, tables_equal)
from .model import (TableModel, table_model)

__all__ = ["DEFAULT_NAME", "FORMAT", "SCHEMA_VERSION", "Table", "available_default_tables", "default_table_path",
           "load_default_table", "load_table", "make_table", "resolve_table", "save_table", "shipped_table", "shipped_table_dir",
           "tables_equal", "TableModel", "table_model"]
