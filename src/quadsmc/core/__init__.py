"""The package's foundations, imported by every layer above: numba's configuration
(`quadsmc.core.jit`), validation (`quadsmc.core.schema`), packed records
(`quadsmc.core.layout`), small compiled vector maths
(`quadsmc.core.vmath`) and provenance (`quadsmc.core.provenance`). Imports nothing from
the rest of quadsmc."""
