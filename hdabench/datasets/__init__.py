"""Suites: the catalog, building, opening (SuiteRef), training tiles, verification."""
