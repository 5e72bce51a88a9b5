//! Benchmark support for viscera (scenes shared by the benches).
