# Sourced by the VM scripts: the Debian archives this machine's apt is configured for (no other
# network is used). Prints "URI SUITE" lines for the bookworm suites of the Debian archive and of
# its security archive, read from /etc/apt/sources.list and /etc/apt/sources.list.d/*.
debian_sources() {
	local f
	for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources; do
		[ -r "$f" ] || continue
		case "$f" in
		*.sources)
			# deb822: one stanza per paragraph.
			awk 'BEGIN { RS = ""; FS = "\n" }
			{
				types = ""; uris = ""; suites = ""
				for (i = 1; i <= NF; i++) {
					if ($i ~ /^Types:/) types = substr($i, 7)
					if ($i ~ /^URIs:/) uris = substr($i, 6)
					if ($i ~ /^Suites:/) suites = substr($i, 8)
				}
				if (types !~ /(^| )deb( |$)/) next
				n = split(uris, u, " "); m = split(suites, s, " ")
				for (a = 1; a <= n; a++) for (b = 1; b <= m; b++) print u[a], s[b]
			}' "$f"
			;;
		*)
			awk '$1 == "deb" { i = 2; if ($2 ~ /^\[/) { while ($i !~ /\]$/) i++; i++ } print $i, $(i + 1) }' "$f"
			;;
		esac
	done | awk '$1 ~ /\/debian(-security)?\/?$/ && $2 ~ /^bookworm/' | sort -u
}

# The mirror that holds the plain "bookworm" suite (what debootstrap needs).
debian_mirror() {
	debian_sources | awk '$2 == "bookworm" { print $1; exit }'
}
