# Lint configuration for api/openapi.json (tests/api/test_openapi_lint.sh).
# recommended-strict is Redocly's recommended rule set with every warning
# raised to an error: the document passes only with zero problems.
extends:
  - recommended-strict
rules:
  # FRAME has no licence file yet, and the document must not invent one.
  # Add info.license (and drop this line) when the project chooses one.
  info-license: off
