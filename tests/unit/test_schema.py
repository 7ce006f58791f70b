#!/usr/bin/env python3
"""test_schema: proto/schema/avatar.v1.schema.json against the test vectors.

The JSON Schema of avatar.v1's messages and of the motion library's manifest
(issue 23, items 10 and 12) must agree with the vectors the codecs pass
(proto/vectors/vectors.json): every valid message, batch and manifest
validates; every invalid one is rejected, except the few whose fault no
schema can see (listed here with the reason, and the list must be exact);
and the manifest the build serves for the embedded default library
validates and keeps the rules the schema cannot say (frames inside their
clip, interruption frames inside their segment, segment ids in order).
Uses Debian's python3-jsonschema (draft 2020-12).

usage: test_schema.py SCHEMA VECTORS MANIFEST
"""
import json
import sys

try:
    import jsonschema
except ImportError:
    print('python3-jsonschema is missing (apt-get install python3-jsonschema)')
    sys.exit(1 if __import__('os').environ.get('CI') == 'true' else 77)

# Invalid vectors a schema cannot reject, and why.
CODEC_ONLY = {
    'hello_avatar_65_bytes': 'a label is at most 64 bytes of UTF-8; a schema counts characters',
    'error_name_disagrees_with_code': "an error's name must be its code's (a lookup)",
    'keyword_ends_before_it_starts': 'end_time >= time compares two members',
}

failures = []


def check(ok, what):
    if not ok:
        failures.append(what)


def validator(schema, ref):
    return jsonschema.Draft202012Validator({'$defs': schema['$defs'], '$ref': ref})


def frame_rules(m):
    """What the schema cannot say about a manifest: [] if it keeps them."""
    bad = []
    nseg = 0
    for c in m['clips']:
        if c['first_segment'] != nseg:
            bad.append(f"clip {c['name']}: first_segment {c['first_segment']}, expected {nseg}")
        nseg += c['segments']
    if nseg != len(m['segments']):
        bad.append(f'{len(m["segments"])} segment rows, the clips say {nseg}')
    for i, (clip, first, last, _active, *cuts) in enumerate(m['segments']):
        if clip >= len(m['clips']) or not first <= last < m['clips'][clip]['frames']:
            bad.append(f'segment {i}: frames {first}..{last} outside its clip')
        if not all(first <= f <= last for f in cuts) or cuts != sorted(cuts):
            bad.append(f'segment {i}: interruption frames {cuts} outside {first}..{last}')
    return bad


def main():
    schema_path, vectors_path, manifest_path = sys.argv[1:4]
    with open(schema_path, encoding='utf-8') as f:
        schema = json.load(f)
    jsonschema.Draft202012Validator.check_schema(schema)
    anyway = jsonschema.Draft202012Validator(schema)
    by_dir = {'to_server': validator(schema, '#/$defs/to_server'),
              'to_client': validator(schema, '#/$defs/from_server')}
    with open(vectors_path, encoding='utf-8') as f:
        vectors = json.load(f)
    passed_invalid = set()
    counts = {'valid': 0, 'invalid': 0}
    for c in vectors['cases']:
        if c['kind'] not in ('json', 'batch'):
            continue
        frames = by_dir.get(c.get('dir'), anyway)
        try:
            doc = json.loads(c['text'])  # duplicate keys: the last counts, as in the codecs
        except json.JSONDecodeError:
            doc = None  # not JSON: no schema applies
        if 'decoded' in c:
            counts['valid'] += 1
            errs = list(frames.iter_errors(doc))
            check(not errs, f"{c['name']}: valid, but the schema says: {errs[:1]}")
            check(frames.is_valid(c['decoded']), f"{c['name']}: its canonical form fails")
        else:
            counts['invalid'] += 1
            if doc is not None and frames.is_valid(doc):
                passed_invalid.add(c['name'])
    check(passed_invalid == set(CODEC_ONLY),
          f'invalid vectors the schema accepts: {sorted(passed_invalid)}, '
          f'expected exactly {sorted(CODEC_ONLY)}')
    manifest = validator(schema, '#/$defs/manifest')
    for m in vectors.get('manifests', []):
        errs = list(manifest.iter_errors(m['manifest']))
        if m['valid']:
            check(not errs, f"{m['name']}: valid, but: {errs[:1]}")
            check(not frame_rules(m['manifest']), f"{m['name']}: {frame_rules(m['manifest'])}")
        else:
            check(bool(errs), f"{m['name']}: invalid, but the schema accepts it")
    check(len(vectors.get('manifests', [])) >= 5, 'the vectors hold manifest cases')
    with open(manifest_path, encoding='utf-8') as f:
        served = json.load(f)
    errs = list(manifest.iter_errors(served))
    check(not errs, f'{manifest_path}: {errs[:1]}')
    check(not frame_rules(served), f'{manifest_path}: {frame_rules(served)[:3]}')
    for f in failures:
        print('FAIL:', f)
    print(f"schema: {counts['valid']} valid and {counts['invalid']} invalid messages, "
          f"{len(vectors.get('manifests', []))} manifests, the served manifest "
          f"({len(served['segments'])} segments): {len(failures)} failed")
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
