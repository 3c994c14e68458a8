"""`quadsitl compare`: seed 000 Table 5.7 per controller over scenario files (scenario, runner, table, page, cli)."""
