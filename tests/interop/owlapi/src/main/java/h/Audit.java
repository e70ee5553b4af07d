package h;

import java.io.File;
import java.util.*;
import java.util.stream.*;
import org.semanticweb.HermiT.ReasonerFactory;
import org.semanticweb.owlapi.apibinding.OWLManager;
import org.semanticweb.owlapi.model.*;
import org.semanticweb.owlapi.profiles.*;
import org.semanticweb.owlapi.reasoner.*;
import org.semanticweb.owlapi.reasoner.structural.StructuralReasonerFactory;

/** OWL 2 DL profile, consistency, unsatisfiable classes, and what HermiT derives beyond the
 *  told hierarchy (class subsumptions, individual types), for each file given. */
public final class Audit {
    static final String CASSIA = "http://cassia.dev/ont#";

    public static void main(String[] args) throws Exception {
        int problems = 0;
        for (String path : args) problems += audit(new File(path));
        System.out.println(problems == 0 ? "ok: no problem found" : "FAIL: " + problems + " problem(s)");
        System.exit(problems == 0 ? 0 : 1);
    }

    static String s(OWLObject o) {
        return o.toString().replace("<" + CASSIA, ":").replace(">", "")
                .replace("<http://www.ontologydesignpatterns.org/ont/dul/DUL.owl#", "dul:")
                .replace("<http://www.ease-crc.org/ont/SOMA.owl#", "soma:")
                .replace("<http://cassia.dev/data#", "data:");
    }

    static int audit(File file) throws Exception {
        System.out.println("== " + file);
        OWLOntologyManager m = OWLManager.createOWLOntologyManager();
        OWLOntology ont = m.loadOntologyFromOntologyDocument(file);
        System.out.println("axioms: " + ont.getAxiomCount() + ", logical: " + ont.getLogicalAxiomCount()
                + ", format: " + m.getOntologyFormat(ont));
        int problems = 0;

        OWLProfileReport report = new OWL2DLProfile().checkOntology(ont);
        Map<String, List<OWLProfileViolation>> byKind = report.getViolations().stream()
                .collect(Collectors.groupingBy(v -> v.getClass().getSimpleName(), TreeMap::new, Collectors.toList()));
        System.out.println("OWL 2 DL violations: " + report.getViolations().size());
        for (var e : byKind.entrySet()) {
            System.out.println("  " + e.getKey() + " x" + e.getValue().size());
            e.getValue().stream().limit(8).forEach(v -> System.out.println("    " + (v.getAxiom() == null ? "(no axiom)" : s(v.getAxiom())) + " | " + v));
        }
        problems += report.getViolations().size();

        // Punning: an IRI with more than one kind of entity.
        Map<IRI, Set<EntityType<?>>> kinds = new TreeMap<>();
        ont.signature().forEach(e -> kinds.computeIfAbsent(e.getIRI(), k -> new TreeSet<>(Comparator.comparing(EntityType::getName))).add(e.getEntityType()));
        System.out.println("punned IRIs:");
        kinds.forEach((iri, ks) -> { if (ks.size() > 1) System.out.println("  " + s(iri) + " " + ks); });

        OWLReasoner told = new StructuralReasonerFactory().createReasoner(ont);
        OWLReasoner r = new ReasonerFactory().createReasoner(ont);
        boolean consistent = r.isConsistent();
        System.out.println("consistent (HermiT): " + consistent);
        if (!consistent) return problems + 1;
        r.precomputeInferences(InferenceType.CLASS_HIERARCHY, InferenceType.CLASS_ASSERTIONS,
                InferenceType.OBJECT_PROPERTY_HIERARCHY);
        Set<OWLClass> unsat = r.getUnsatisfiableClasses().getEntitiesMinusBottom();
        System.out.println("unsatisfiable classes: " + unsat.stream().map(Audit::s).sorted().toList());
        problems += unsat.size();

        System.out.println("note: subsumptions HermiT derives that are not told:");
        List<OWLClass> classes = ont.classesInSignature().sorted().toList();
        for (OWLClass c : classes) {
            Set<OWLClass> inf = new TreeSet<>(r.getSuperClasses(c, false).entities().collect(Collectors.toSet()));
            inf.addAll(r.getEquivalentClasses(c).entities().collect(Collectors.toSet()));
            Set<OWLClass> t = told.getSuperClasses(c, false).entities().collect(Collectors.toSet());
            t.addAll(told.getEquivalentClasses(c).entities().collect(Collectors.toSet()));
            inf.removeAll(t);
            inf.remove(c);
            inf.remove(m.getOWLDataFactory().getOWLThing());
            if (!inf.isEmpty()) System.out.println("  " + s(c) + " < " + inf.stream().map(Audit::s).toList());
        }

        System.out.println("note: individual types HermiT derives beyond the told hierarchy (from domains and ranges):");
        Map<String, List<String>> surprising = new TreeMap<>();
        for (OWLNamedIndividual i : ont.individualsInSignature().sorted().toList()) {
            Set<OWLClass> inf = r.getTypes(i, false).entities().collect(Collectors.toCollection(TreeSet::new));
            Set<OWLClass> t = new HashSet<>();
            ont.classAssertionAxioms(i).forEach(ax -> {
                if (!ax.getClassExpression().isAnonymous()) {
                    OWLClass c = ax.getClassExpression().asOWLClass();
                    t.add(c);
                    t.addAll(told.getSuperClasses(c, false).entities().toList());
                    t.addAll(told.getEquivalentClasses(c).entities().toList());
                }
            });
            inf.removeAll(t);
            inf.remove(m.getOWLDataFactory().getOWLThing());
            if (!inf.isEmpty()) {
                String key = inf.stream().map(Audit::s).toList().toString();
                surprising.computeIfAbsent(key, k -> new ArrayList<>()).add(s(i) + (t.isEmpty() ? " (untyped)" : ""));
            }
        }
        surprising.forEach((k, v) -> System.out.println("  +" + k + ": " + v.size() + " e.g. " + v.stream().limit(6).toList()));
        r.dispose();
        return problems;
    }
}
