"""Writing kitchens: the spec format, the catalogue, the builder, the compiler and the checks needing no physics."""
