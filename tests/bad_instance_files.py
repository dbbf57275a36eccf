"""The table of bad instance files shared by the reader's tests and the CLI's tests."""

GOOD = '"positions": [[0, 0], [1, 0]], "orientations": [0.0, 1.0]'

#: Every kind of bad instance file: (file text, field the error names or None for the
#: whole file, words in the message).
BAD_FILES = [
    ("{", None, "invalid JSON"),
    ("", None, "invalid JSON"),
    ("[1, 2]", None, "top level"),
    ('"instance"', None, "top level"),
    ('{"positions": [[0, 0]]}', "orientations", "is missing"),
    ('{"orientations": [0.0]}', "positions", "is missing"),
    ('{"positions": [[0, 0]], "orientations": 0.5}', "orientations", "must be a list"),
    ('{"positions": [[0, 0]], "orientations": [true]}', "orientations", "entry 0"),
    ('{"positions": {"x": 0}, "orientations": [0.0]}', "positions", "must be a list"),
    ('{"positions": [[0, 0, 1]], "orientations": [0.0]}', "positions", "row 0"),
    ('{"positions": [[0, 0], [1, 1]], "orientations": [0.0]}', "positions", "has 2 rows"),
    ('{"positions": [[0, "a"]], "orientations": [0.0]}', "positions", "row 0"),
    ('{"positions": [[0, 0]], "orientations": [NaN]}', "orientations", "NaN"),
    ('{"positions": [[0, Infinity]], "orientations": [0.0]}', "positions", "Infinity"),
    ('{"positions": [[0, 0]], "orientations": [-Infinity]}', "orientations", "-Infinity"),
    ('{"positions": [[0, 0]], "orientations": [1e999]}', "orientations", "not a finite number"),
    ('{"positions": [[0, 0]], "orientations": [1' + "0" * 400 + "]}", "orientations",
     "not a finite number"),
    ('{"positions": [], "orientations": []}', "orientations", "n >= 1"),
    ('{"format": "tsplib", ' + GOOD + "}", "format", "unknown format"),
    ('{"version": 2, ' + GOOD + "}", "version", "unsupported version"),
    ('{"version": "1", ' + GOOD + "}", "version", "unsupported version"),
    ('{"version": true, ' + GOOD + "}", "version", "unsupported version"),
    ('{"name": 5, ' + GOOD + "}", "name", "non-empty string"),
    ('{"meta": [], ' + GOOD + "}", "meta", "JSON object"),
    ('{"meta": {"x": NaN}, ' + GOOD + "}", "meta.x", "not a finite number"),
    ('{"reference": {"propagation": {"value": Infinity}}, ' + GOOD + "}",
     "reference.propagation.value", "not a finite number"),
    # Python refuses to convert integer literals of more than 4300 digits at all.
    ('{"positions": [[0, 0]], "orientations": [' + "7" * 5000 + "]}", "orientations",
     "not a finite number"),
    ('{"meta": {"seed": ' + "9" * 5000 + "}, " + GOOD + "}", "meta.seed", "not a finite number"),
    # A lone surrogate escape cannot be printed, hashed or stored.
    ('{"name": "\\ud800", ' + GOOD + "}", "name", "not valid Unicode"),
    ('{"meta": {"family": ["\\udfff"]}, ' + GOOD + "}", "meta.family.0", "not valid Unicode"),
    # Magnitudes whose meeting points or angle reduction leave float64's range.
    ('{"positions": [[0, 0], [1e300, 0]], "orientations": [0.0, 1.0]}', "positions",
     "must lie within"),
    ('{"positions": [[0, 0], [1, 0], [2, 0], [3, 0], [4, 0]], '
     '"orientations": [1e308, -1e308, 1e300, 7e307, 3.0]}', "orientations", "must lie within"),
]
