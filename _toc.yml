format: jb-book
root: book/intro
parts:
  - caption: Front matter
    numbered: false
    chapters:
      - file: book/how-to-read
      - file: book/notation
      - file: book/glossary
  - caption: Models
    numbered: 1
    chapters:
      - file: notebooks/ch1-unicycle
      - file: notebooks/ch2-leader-follower
  - caption: Controllers
    numbered: 1
    chapters:
      - file: book/ch3-controllers
        sections:
          - file: notebooks/ch3-1-sliding-mode-basics
          - file: notebooks/ch3-2-integral-sliding-mode
          - file: notebooks/ch3-3-pid
          - file: notebooks/ch3-4-backstepping
  - caption: Results
    numbered: 1
    chapters:
      - file: book/ch4-results
        sections:
          - file: notebooks/ch4-2-line
          - file: notebooks/ch4-3-circle
          - file: notebooks/ch4-4-figure-eight
          - file: notebooks/ch4-5-1-fixed
          - file: notebooks/ch4-5-2-variable
          - file: notebooks/ch4-6-1-readings
          - file: notebooks/ch4-6-2-slip
          - file: notebooks/ch4-6-3-claims
  - caption: Beyond the thesis
    numbered: 1
    chapters:
      - file: book/ch5-beyond
        sections:
          - file: notebooks/ch5-1-realism
          - file: notebooks/ch5-2-fair-comparison
          - file: notebooks/ch5-3-safety
          - file: notebooks/ch5-4-tuning
          - file: notebooks/ch5-5-scale
  - caption: Appendices
    numbered: false
    chapters:
      - file: notebooks/appendix-errata
      - file: book/api
        sections:
          - file: book/api/core
          - file: book/api/symbolic
          - file: book/api/thesis
          - file: book/api/interactive
          - file: book/api/studies
      - file: book/live-panels
      - file: book/accessibility
      - file: book/bibliography
