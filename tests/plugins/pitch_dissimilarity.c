/* pitch_dissimilarity.c — the test suite's copy of the README's plug-in:
 * built from examples/effects/pitch_dissimilarity.c itself, so the HTTP loop
 * of tests/server/test_plugins.c proves the example as printed. */
#include "examples/effects/pitch_dissimilarity.c"
