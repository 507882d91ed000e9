// The portability report as one HTML page with no external resources: devices, the failing cells,
// then the matrix of ops by configuration. Each cell shows the share of its tolerance used (its
// margin) and its device time, coloured by the margin; clicking a column header sorts the rows by
// it (a few lines of inline script; without script the page keeps its failing-first order).
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "portability_report.hpp"

namespace offnet::cli {
namespace {

std::string esc(const std::string& s) {
    std::string o;
    for (const char c : s) {
        switch (c) {
            case '&': o += "&amp;"; break;
            case '<': o += "&lt;"; break;
            case '>': o += "&gt;"; break;
            case '"': o += "&quot;"; break;
            case '\'': o += "&#39;"; break;
            default: o += c;
        }
    }
    return o;
}

std::string str(const Json& j) {
    if (j.is_string()) return j.get<std::string>();
    if (j.is_null()) return "";
    return j.dump();
}

// The page shows a field a report left out as blank.
std::string field(const Json& j, const char* key) { return str(json_field(j, key)); }

std::string num(const char* format, double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, format, v);
    return buf;
}

double margin_of(const Json& cell) { return cell["margin"].is_null() ? INFINITY : cell["margin"].get<double>(); }

// Failing red; then amber, yellow, light and full green as the margin falls by decades.
const char* colour(double m, bool passed) {
    if (!passed || m > 1) return "#f2a0a0";
    if (m > 0.3) return "#ffd27f";
    if (m > 0.03) return "#fff1a8";
    if (m > 1e-3) return "#d6efc0";
    return "#b5e2b5";
}

std::string margin_text(double m, bool passed) {
    if (!std::isfinite(m)) return "FAIL (non-finite)";
    if (!passed || m > 1) return "FAIL " + num("%.3g", m) + "x";
    return num("%.2g", m * 100) + "%";
}

const char* kStyle = R"(body{font-family:sans-serif;margin:1.5em;color:#222}
table{border-collapse:collapse;margin:0.5em 0 1.5em}
th,td{border:1px solid #bbb;padding:2px 6px;font-size:12px;text-align:left;vertical-align:top}
thead th{background:#eee;position:sticky;top:0}
#matrix thead th{cursor:pointer}
#matrix td{text-align:right;white-space:nowrap}
td small{color:#555}
.legend span{display:inline-block;padding:2px 8px;margin-right:4px;border:1px solid #bbb;font-size:12px})";

const char* kScript = R"(<script>
(function () {
  var table = document.getElementById('matrix');
  if (!table) return;
  var body = table.tBodies[0], sortedBy = null, direction = 1;
  function key(row, col) {
    if (col < 0) return row.getAttribute('data-op');
    var m = row.cells[col + 1].getAttribute('data-margin');
    return m === null ? -1 : (m === 'inf' ? Infinity : parseFloat(m));
  }
  var heads = table.tHead.querySelectorAll('th[data-col]');
  for (var i = 0; i < heads.length; ++i) {
    heads[i].addEventListener('click', function () {
      var col = parseInt(this.getAttribute('data-col'), 10);
      direction = sortedBy === col ? -direction : (col < 0 ? 1 : -1);
      sortedBy = col;
      var rows = Array.prototype.slice.call(body.rows);
      rows.sort(function (a, b) {
        var x = key(a, col), y = key(b, col);
        return x < y ? -direction : x > y ? direction : 0;
      });
      rows.forEach(function (r) { body.appendChild(r); });
    });
  }
  document.documentElement.setAttribute('data-sortable', 'ready');
})();
</script>)";

}  // namespace

std::string portability_html(const Json& report) {
    const Json& configs = report["configurations"];
    // The ops in first-seen order, and each configuration's cell per op.
    std::vector<std::string> ops;
    std::map<std::string, std::vector<const Json*>> cells;
    for (size_t c = 0; c < configs.size(); ++c)
        for (const Json& cell : configs[c]["cells"]) {
            const std::string id = cell["model"].get<std::string>() + "/" + cell["op"].get<std::string>();
            auto& row = cells[id];
            if (row.empty()) {
                ops.push_back(id);
                row.assign(configs.size(), nullptr);
            }
            row[c] = &cell;
        }
    std::vector<std::string> failing_ops, passing_ops;
    std::ostringstream failing_list;
    size_t failing_cells = 0, total_cells = 0;
    for (const std::string& id : ops) {
        bool fails = false;
        for (size_t c = 0; c < configs.size(); ++c) {
            const Json* cell = cells[id][c];
            if (!cell) continue;
            ++total_cells;
            if ((*cell)["passed"]) continue;
            fails = true;
            ++failing_cells;
            if (is_did_not_run(*cell)) {
                failing_list << "<tr><td>" << esc(configs[c]["key"]) << "</td><td>" << esc(id)
                             << "</td><td colspan=\"5\">did not run: " << esc(field(configs[c], "error"))
                             << "</td></tr>\n";
                continue;
            }
            failing_list << "<tr><td>" << esc(configs[c]["key"]) << "</td><td>" << esc(id) << "</td><td>"
                         << esc(field((*cell), "max_abs")) << "</td><td>" << esc(field((*cell), "nmse")) << "</td><td>"
                         << esc(margin_text(margin_of(*cell), false)) << "</td><td>" << esc(field((*cell), "tolerance"))
                         << "</td><td>" << esc(field((*cell), "variant")) << "</td></tr>\n";
        }
        (fails ? failing_ops : passing_ops).push_back(id);
    }
    std::ostringstream h;
    h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>offnet portability report</title>"
      << "<style>" << kStyle << "</style></head>\n<body>\n<h1>offnet portability report</h1>\n";
    const Json& size = report["network_size"];
    h << "<p>" << esc(field(json_field(report, "tool"), "name")) << " "
      << esc(field(json_field(report, "tool"), "version")) << " (" << esc(field(json_field(report, "tool"), "revision"))
      << "), CPU " << esc(field(report, "cpu")) << ". Networks at " << str(size[0]) << "x" << str(size[1]) << "; "
      << configs.size() << " configurations, " << ops.size() << " ops, " << total_cells << " cells, <b>"
      << failing_cells << " failing</b>. Each cell: the share of its "
      << "tolerance the worst element or the NMSE used (100% is the bar), and the op's device time.</p>\n";
    h << "<h2>Configurations</h2>\n<table id=\"configurations\"><thead><tr><th>configuration</th><th>device</th>"
         "<th>driver</th><th>Vulkan</th><th>subgroup</th><th>shared memory</th><th>storage buffer range</th>"
         "<th>texel buffer elements</th><th>fp16 storage</th><th>status</th><th>seconds</th></tr></thead><tbody>\n";
    for (const Json& c : configs) {
        const Json& d = json_field(c, "device");
        h << "<tr><td>" << esc(c["key"]) << "</td><td>" << esc(field(d, "name")) << "</td><td>"
          << esc(field(d, "driver")) << "</td><td>" << esc(field(d, "api_version")) << "</td><td>"
          << esc(field(d, "subgroup_size")) << "</td><td>" << esc(field(d, "max_shared_memory_bytes")) << "</td><td>"
          << esc(field(d, "max_storage_buffer_range")) << "</td><td>" << esc(field(d, "max_texel_buffer_elements"))
          << "</td><td>" << esc(field(d, "fp16_storage")) << "</td><td>" << esc(field(c, "status"))
          << (json_field(c, "error").is_string() ? ": " + esc(field(c, "error")) : "") << "</td><td>"
          << esc(json_field(c, "seconds").is_number() ? num("%.1f", json_field(c, "seconds").get<double>()) : "")
          << "</td></tr>\n";
    }
    h << "</tbody></table>\n<h2>Failing cells</h2>\n";
    if (failing_cells == 0) {
        h << "<p id=\"failing\">None: every cell is within its tolerance.</p>\n";
    } else {
        h << "<table id=\"failing\"><thead><tr><th>configuration</th><th>op</th><th>max abs</th><th>NMSE</th>"
             "<th>margin</th><th>tolerance</th><th>variant</th></tr></thead><tbody>\n"
          << failing_list.str() << "</tbody></table>\n";
    }
    h << "<h2>Matrix</h2>\n<p class=\"legend\">margin: <span style=\"background:#b5e2b5\">&lt; 0.1%</span>"
         "<span style=\"background:#d6efc0\">&lt; 3%</span><span style=\"background:#fff1a8\">&lt; 30%</span>"
         "<span style=\"background:#ffd27f\">&le; 100%</span><span style=\"background:#f2a0a0\">fails</span>"
         "<span style=\"background:#eee\">not run</span> (click a column header to sort by it)</p>\n";
    h << "<table id=\"matrix\"><thead><tr><th data-col=\"-1\">op</th>";
    for (size_t c = 0; c < configs.size(); ++c)
        h << "<th data-col=\"" << c << "\">" << esc(configs[c]["key"]) << "</th>";
    h << "</tr></thead><tbody>\n";
    for (const auto* list : {&failing_ops, &passing_ops})
        for (const std::string& id : *list) {
            h << "<tr data-op=\"" << esc(id) << "\"" << (list == &failing_ops ? " data-failing=\"1\"" : "") << "><th>"
              << esc(id) << "</th>";
            for (size_t c = 0; c < configs.size(); ++c) {
                const Json* cell = cells[id][c];
                if (!cell) {
                    h << "<td style=\"background:#eee\">&mdash;</td>";
                    continue;
                }
                if (is_did_not_run(*cell)) {  // the part threw: grey, with the configuration's error
                    h << "<td data-margin=\"inf\" style=\"background:#eee\" title=\"" << esc(field(configs[c], "error"))
                      << "\">did not run</td>";
                    continue;
                }
                const double m = margin_of(*cell);
                const bool passed = (*cell)["passed"];
                const std::string ms =
                    (*cell)["device_ms"].is_number() ? num("%.3g ms", (*cell)["device_ms"].get<double>()) : "";
                h << "<td data-margin=\"" << (std::isfinite(m) ? num("%.6g", m) : "inf")
                  << "\" style=\"background:" << colour(m, passed) << "\" title=\"max abs "
                  << esc(field((*cell), "max_abs")) << ", max rel " << esc(field((*cell), "max_rel")) << ", NMSE "
                  << esc(field((*cell), "nmse")) << "; tolerance " << esc(field((*cell), "tolerance")) << " (abs "
                  << esc(field((*cell), "tol_abs")) << " + rel " << esc(field((*cell), "tol_rel")) << ", NMSE "
                  << esc(field((*cell), "tol_nmse")) << "); variant " << esc(field((*cell), "variant")) << "\">"
                  << esc(margin_text(m, passed)) << "<br><small>" << esc(ms) << "</small></td>";
            }
            h << "</tr>\n";
        }
    h << "</tbody></table>\n" << kScript << "\n</body></html>\n";
    return h.str();
}

}  // namespace offnet::cli
