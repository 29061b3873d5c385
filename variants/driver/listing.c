#include "listing.h"

#include "core/kernel.h"
#include "core/variant.h"
#include "json.h"

static const char *const pass_when_names[SPH_PASS_WHEN_COUNT] = {
    [SPH_PASS_ALWAYS] = "always",
    [SPH_PASS_PAIRS] = "pairs",
    [SPH_PASS_NO_PAIRS] = "no_pairs",
    [SPH_PASS_DENSITY_PAIRS] = "density_pairs",
    [SPH_PASS_TAIT] = "tait",
    [SPH_PASS_TAIT_PAIRS] = "tait_pairs",
};

static void traffic_field(FILE *out, const char *key, const sph_traffic *t, int last)
{
    fprintf(out, "\"%s\": {", key);
    sph_json_number_field(out, "records", t->records, 0);
    sph_json_number_field(out, "reals", t->reals, 0);
    sph_json_number_field(out, "words", t->words, 0);
    sph_json_number_field(out, "raw", t->raw, 1);
    fputs(last ? "}" : "}, ", out);
}

/* The variant's memory model (core/variant.h), or null without one. */
static void memory_field(FILE *out, const sph_memory_model *m)
{
    fputs("\"memory\": ", out);
    if (!m) {
        fputs("null, ", out);
        return;
    }
    fputs("{", out);
    sph_json_string_field(out, "layout", m->layout, 0);
    sph_json_bool_field(out, "terms_per_candidate", m->terms_per_candidate, 0);
    sph_json_number_field(out, "lookup_flops", m->lookup_flops, 0);
    sph_json_number_field(out, "prepare_flops", m->prepare_flops, 0);
    sph_json_string_field(out, "note", m->note, 0);
    fputs("\"passes\": [", out);
    for (int i = 0; i < SPH_MAX_PASSES && m->passes[i].name; ++i) {
        const sph_pass *p = &m->passes[i];
        fputs(i ? ", {" : "{", out);
        sph_json_string_field(out, "name", p->name, 0);
        traffic_field(out, "read", &p->read, 0);
        traffic_field(out, "write", &p->write, 0);
        sph_json_string_field(out, "when", pass_when_names[p->when], 0);
        sph_json_bool_field(out, "per_sort", p->per_sort, 1);
        fputs("}", out);
    }
    fputs("]}, ", out);
}

static void print_json(FILE *out)
{
    const sph_variant *setup = sph_variant_for_setup();
    /* What the roofline needs of this build beside each variant's model. */
    fprintf(out, "{\"record_bytes\": %zu, \"real_bytes\": %zu, \"word_bytes\": %zu, ",
            sizeof(sph_particle), sizeof(real), sizeof(uint32_t));
    fprintf(out, "\"flops\": {\"distance\": %d, \"escape_test\": %d}, ", SPH_FLOPS_DISTANCE,
            SPH_FLOPS_ESCAPE_TEST);
    fputs("\"variants\": [", out);
    for (size_t i = 0; i < sph_variant_count(); ++i) {
        const sph_variant *v = sph_variant_at(i);
        fputs(i ? ", {" : "{", out);
        sph_json_string_field(out, "name", v->name, 0);
        sph_json_bool_field(out, "parallel", v->parallel, 0);
        fprintf(out, "\"pair_visits\": %d, ", v->pair_visits);
        sph_json_bool_field(out, "reorders", v->reorders, 0);
        sph_json_bool_field(out, "sorted_cells", v->sorted_cells, 0);
        sph_json_bool_field(out, "skin_lists", v->skin_lists, 0);
        fprintf(out, "\"cost_exponent\": %d, ", v->cost_exponent);
        sph_json_bool_field(out, "oracle", v->oracle, 0);
        sph_json_bool_field(out, "recommended", v == sph_variant_recommended(), 0);
        sph_json_bool_field(out, "setup", v == setup, 0);
        sph_json_bool_field(out, "vector_pairs", v->vector_pairs, 0);
        memory_field(out, v->memory);
        sph_json_string_field(out, "description", v->description, 1);
        fputs("}", out);
    }
    fputs("]}\n", out);
}

static const char *yes_no(int value)
{
    return value ? "yes" : "no";
}

static void print_table(FILE *out)
{
    fprintf(out, "%-12s %-8s %-11s %-8s %-6s %s\n", "name", "parallel", "pair visits",
            "reorders", "cost", "description");
    for (size_t i = 0; i < sph_variant_count(); ++i) {
        const sph_variant *v = sph_variant_at(i);
        char cost[16];
        snprintf(cost, sizeof cost, v->cost_exponent == 1 ? "O(n)" : "O(n^%d)", v->cost_exponent);
        fprintf(out, "%-12s %-8s %-11d %-8s %-6s %s%s%s\n", v->name, yes_no(v->parallel),
                v->pair_visits, yes_no(v->reorders), cost, v->description,
                v->oracle ? " [the oracle]" : "",
                v == sph_variant_recommended() ? " [the default]" : "");
    }
}

void sph_print_variants(FILE *out, int json)
{
    if (json)
        print_json(out);
    else
        print_table(out);
}
