#include "listing.h"

#include "core/variant.h"
#include "json.h"

static void print_json(FILE *out)
{
    const sph_variant *setup = sph_variant_for_setup();
    fputs("{\"variants\": [", out);
    for (size_t i = 0; i < sph_variant_count(); ++i) {
        const sph_variant *v = sph_variant_at(i);
        fputs(i ? ", {" : "{", out);
        sph_json_string_field(out, "name", v->name, 0);
        sph_json_bool_field(out, "parallel", v->parallel, 0);
        fprintf(out, "\"pair_visits\": %d, ", v->pair_visits);
        sph_json_bool_field(out, "reorders", v->reorders, 0);
        sph_json_bool_field(out, "sorted_cells", v->sorted_cells, 0);
        fprintf(out, "\"cost_exponent\": %d, ", v->cost_exponent);
        sph_json_bool_field(out, "oracle", v->oracle, 0);
        sph_json_bool_field(out, "recommended", v == sph_variant_recommended(), 0);
        sph_json_bool_field(out, "setup", v == setup, 0);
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
