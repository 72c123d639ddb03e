from cartilage_contact.cli import main

raise SystemExit(main())
