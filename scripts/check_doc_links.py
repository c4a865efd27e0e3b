#!/usr/bin/env python3
# Every relative link (and #anchor) in README.md and docs/**/*.md must point to an existing file or
# heading: /usr/bin/python3 scripts/check_doc_links.py
import re, os, sys, glob
root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
files = [os.path.join(root, 'README.md')] + sorted(glob.glob(os.path.join(root, 'docs', '**', '*.md'), recursive=True))
def slugs(path):
    out = set()
    in_code = False
    for line in open(path):
        if line.startswith('```'):
            in_code = not in_code
        if in_code: continue
        m = re.match(r'^(#+)\s+(.*)$', line)
        if m:
            t = m.group(2).strip().lower()
            t = re.sub(r'[^\w\- ]', '', t)   # drop punctuation (GitHub style)
            out.add(t.replace(' ', '-'))
    return out
bad = 0; n = 0
for f in files:
    text = open(f).read()
    text_nocode = re.sub(r'```.*?```', '', text, flags=re.S)
    text_nocode = re.sub(r'`[^`\n]*`', '', text_nocode)
    for m in re.finditer(r'!?\[[^\]]*\]\(([^)\s]+)\)', text_nocode):
        link = m.group(1)
        if re.match(r'^[a-z]+://', link) or link.startswith('mailto:'): continue
        n += 1
        path, _, anchor = link.partition('#')
        target = os.path.normpath(os.path.join(os.path.dirname(f), path)) if path else f
        if not os.path.exists(target):
            print(f'MISSING {os.path.relpath(f, root)}: {link}'); bad += 1; continue
        if anchor and target.endswith('.md') and anchor not in slugs(target):
            print(f'ANCHOR  {os.path.relpath(f, root)}: {link}'); bad += 1
print(f'{n} relative links checked in {len(files)} files, {bad} broken')
sys.exit(1 if bad else 0)
