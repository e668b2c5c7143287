#!/usr/bin/env bash
# Checks the documentation against the tree, in seconds and without a build:
#  - every repository-relative link in README.md and docs/*.md resolves to a file or folder inside
#    the repository (and a #anchor to a heading of the linked Markdown file);
#  - the shell commands in fenced sh/bash blocks name things that exist: scripts/, configs/,
#    weights/ and docs/ paths, executables (`build/bin/<tool>`: a target defined in CMake) and
#    their --flags (declared as an option somewhere in the sources); in README.md every other
#    repository-relative path must exist or be written by an earlier command (the value of --out,
#    --contact-sheet, --video, --png, --stats, or mkdir -p), or be declared in the block by a
#    comment line the reader sees: `# yours: PATH ...` (the reader's own data) or
#    `# writes: PATH ...` (what a script in the block writes, e.g. under runs/).
#  - no committed file, text or binary, holds an absolute machine path (below tmp, home, work,
#    root or Users at the file system's root): cards, seeds and figures record relative paths.
# It is a light check: it does not run the commands. One line per problem; exit 1 if any.
#   scripts/check_docs.sh
set -euo pipefail
cd "$(dirname "$0")/.."
exec python3 - "$@" <<'EOF'
import glob, os, re, shlex, sys

root = os.getcwd()
problems = []

def rel(p):
    return os.path.relpath(p, root)

def slug(heading):  # GitHub's: lower case, punctuation dropped, spaces to hyphens
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")

def anchors(path):
    out, fence = set(), False
    for line in open(path, encoding="utf-8"):
        if line.startswith("```"):
            fence = not fence
        elif not fence and line.startswith("#"):
            out.add(slug(line.lstrip("#")))
    return out

def fenced_blocks(path):
    blocks, cur, lang = [], None, None
    for n, line in enumerate(open(path, encoding="utf-8"), 1):
        if line.startswith("```"):
            if cur is None:
                lang, cur = line[3:].strip(), []
            else:
                blocks.append((lang, cur))
                cur = None
        elif cur is not None:
            cur.append((n, line.rstrip("\n")))
    return blocks

docs = ["README.md"] + sorted(glob.glob("docs/*.md"))

# 1. Links.
link_re = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)|!\[[^\]]*\]\(([^)\s]+)\)")
for doc in docs:
    fence = False
    for n, line in enumerate(open(doc, encoding="utf-8"), 1):
        if line.startswith("```"):
            fence = not fence
            continue
        if fence:
            continue
        for m in link_re.finditer(line):
            target = m.group(1) or m.group(2)
            if re.match(r"^[a-z]+:", target):
                continue  # http:, https:, mailto:
            path, _, anchor = target.partition("#")
            full = os.path.normpath(os.path.join(os.path.dirname(doc), path)) if path else doc
            where = f"{doc}:{n}: link {target}"
            if not (full == root or rel(os.path.abspath(full)).split(os.sep)[0] != ".."):
                problems.append(f"{where}: points outside the repository")
            elif not os.path.exists(full):
                problems.append(f"{where}: no such file")
            elif anchor and full.endswith(".md") and anchor not in anchors(full):
                problems.append(f"{where}: no heading #{anchor} in {rel(full)}")

# 2. Commands.
tools = set()
for cm in glob.glob("**/CMakeLists.txt", recursive=True) + glob.glob("**/*.cmake", recursive=True):
    if cm.startswith("build"):
        continue
    tools.update(re.findall(r"(?:lapfov_executable|add_executable)\(\s*([A-Za-z0-9_]+)",
                            open(cm, encoding="utf-8").read()))
flags = set()
for src in glob.glob("**/*.cpp", recursive=True) + glob.glob("**/*.hpp", recursive=True):
    if src.startswith("build"):
        continue
    for group in re.findall(r"\"((?:-[A-Za-z0-9],)?--[A-Za-z0-9-]+(?:,--?[A-Za-z0-9-]+)*)\"",
                            open(src, encoding="utf-8", errors="replace").read()):
        flags.update(f for f in group.split(",") if f.startswith("--"))
flags.update({"--help", "--config"})
writes = {"--out", "--contact-sheet", "--video", "--png", "--stats"}
checked_prefixes = ("scripts/", "configs/", "weights/", "docs/", "experiments/", "bench/")

def commands(block):
    text, start = "", None
    for n, line in block:
        s = line.strip()
        if start is None:
            start = n
        text += " " + (s[:-1] if s.endswith("\\") else s)
        if not s.endswith("\\"):
            yield start, text
            text, start = "", None
    if text.strip():
        yield start, text

for doc in docs:
    strict = doc == "README.md"
    created = set()
    for lang, block in fenced_blocks(doc):
        if lang not in ("sh", "bash", "shell", "console"):
            continue
        for _, line in block:
            if line.strip().startswith(("# yours:", "# writes:")):
                created.update(os.path.normpath(w) for w in line.split(":", 1)[1].split())
        for n, cmd in commands(block):
            try:
                words = shlex.split(cmd, comments=True)
            except ValueError:
                words = cmd.split("#")[0].split()
            where = f"{doc}:{n}"
            tool, prev = None, None
            for w in words:
                if w in ("&&", "||", ";", "|"):
                    tool, prev = None, None
                    continue
                m = re.match(r"^(?:\$BIN|\$\{BIN\}|[\w./-]*build[\w-]*/bin)/([A-Za-z0-9_]+)$", w)
                if m:
                    tool = m.group(1)
                    if tool not in tools:
                        problems.append(f"{where}: {w}: no executable target '{tool}' in CMake")
                elif tool and w.startswith("--"):
                    f = w.split("=", 1)[0]
                    if f not in flags:
                        problems.append(f"{where}: {tool} {f}: no such option in the sources")
                    if "=" in w and f in writes:
                        created.add(os.path.normpath(w.split("=", 1)[1]))
                elif "/" in w and not w.startswith(("-", "$", "http", "~")) and not re.search(r"[{}*<>|]", w):
                    p = os.path.normpath(w)
                    made = prev in writes or (prev == "-p" and words[0] == "mkdir")
                    if made:
                        created.add(p)
                    elif p.startswith(checked_prefixes) or strict:
                        inside = any(p == c or p.startswith(c + os.sep) for c in created)
                        if not os.path.exists(p) and not inside:
                            problems.append(f"{where}: {w}: no such file, and no earlier command writes it "
                                        "(declare it with '# yours: PATH' or '# writes: PATH')")
                prev = w

# 3. Absolute machine paths, in every file git tracks (every file, outside a git checkout).
import subprocess
try:  # the files under this folder that git tracks, relative to it
    out = subprocess.run(["git", "ls-files", "-z"], capture_output=True, check=True).stdout
    tracked = [t for t in out.decode("utf-8", "surrogateescape").split("\0") if t]
except (OSError, subprocess.CalledProcessError):  # no git, or not a checkout: the tree, less what
    tracked = []                                   # builds and runs write
    for d, dirs, fs in os.walk(root):
        dirs[:] = [x for x in dirs if x != ".git" and not x.startswith("build") and x not in ("runs", "out")]
        tracked += [rel(os.path.join(d, f)) for f in fs]
machine_path = re.compile(rb"(?<![\w.~-])/(?:tmp|home|work|root|Users)/[\w.+-]*")
for f in sorted(t for t in tracked if os.path.isfile(t)):
    with open(f, "rb") as fh:
        m = machine_path.search(fh.read())
    if m:
        problems.append(f"{f}: holds an absolute machine path ({m.group().decode(errors='replace')}); "
                        "record a repository-relative one")

for p in problems:
    print("check_docs: " + p)
if problems:
    sys.exit(1)
print(f"check_docs: {len(docs)} documents: links and commands OK; {len(tracked)} files: no machine path")
EOF
