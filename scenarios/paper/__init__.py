"""The paper's four scenarios (section IV), its claims and the report."""
