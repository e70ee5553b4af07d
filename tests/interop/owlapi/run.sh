#!/bin/sh
# Usage: run.sh [FILE ...]   (OWL API 5 + HermiT; the first run fetches them from Maven Central
# into target/lib). With no FILE: ontology/cassia.ttl, then the asserted graphs (ontology +
# instances) and all the graphs of a freshly seeded store (REASONER=hermit|owlrl builds it).
set -e
cd "$(dirname "$0")"
[ -d target/lib ] || mvn -q -B dependency:copy-dependencies -DoutputDirectory=target/lib
mkdir -p target/classes
javac -encoding UTF-8 -d target/classes -cp "target/lib/*" src/main/java/h/*.java
if [ $# -eq 0 ]; then
    "${PYTHON:-../../../.venv/bin/python}" export.py target/export "${REASONER:-hermit}"
    set -- ../../../ontology/cassia.ttl target/export/asserted.nt target/export/all.nt
fi
exec java -Dorg.slf4j.simpleLogger.defaultLogLevel=warn -cp "target/classes:target/lib/*" h.Audit "$@"
