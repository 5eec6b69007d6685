# Prometheus scrape configuration for wirefit think servers: the HTTP
# endpoint of wirefit-server (--http; 127.0.0.1:7780 in
# deploy/wirefit-server.conf). Add one target per server.
global:
  scrape_interval: 5s
scrape_configs:
  - job_name: wirefit
    metrics_path: /metrics
    static_configs:
      - targets: ["127.0.0.1:7780"]
